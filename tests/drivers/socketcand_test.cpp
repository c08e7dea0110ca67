#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <thread>
#include <vector>

#include "rig/drivers/error.h"
#include "rig/drivers/imu_source.h"
#include "rig/sim/serve/can_server.h"
#include "rig/sim/serve/imu_publisher.h"
#include "test_util.h"

using namespace rig::drivers;
using rig::test::test_port;

TEST(Socketcand, FramesBothWaysOnLoopback) {
  const int port = test_port(1);
  const std::string spec = "socketcand:127.0.0.1:" + std::to_string(port) + ":can0";
  auto server = rig::sim::serve::open_can_server(spec);
  auto client = open_can(spec);
  CanFrame f;
  f.id = 0x123;
  f.len = 3;
  f.data = {1, 2, 0xFF};
  // client -> server
  client->send(f);
  std::vector<CanFrame> got(4);
  size_t n = 0;
  for (int i = 0; i < 100 && n == 0; ++i) n = server->receive(got, std::chrono::milliseconds(10));
  ASSERT_EQ(n, 1u);
  EXPECT_EQ(got[0], f);
  // server -> client, extended id too
  CanFrame e;
  e.id = 0x1ABCDE0;
  e.flags = CanFrame::kExtended;
  e.len = 8;
  e.data = {9, 8, 7, 6, 5, 4, 3, 2};
  server->send(e);
  n = client->receive(got, std::chrono::milliseconds(1000));
  ASSERT_EQ(n, 1u);
  EXPECT_EQ(got[0], e);
}

TEST(Socketcand, CarriesA2kHzImuAtTimeScale10WithoutLoss) {
  // GIVEN the emulator's socketcand server and a 2 kHz IMU at time scale 10
  const int port = test_port(2);
  const std::string spec = "socketcand:127.0.0.1:" + std::to_string(port) + ":can0";
  auto server = rig::sim::serve::open_can_server(spec);
  CanImuSource src(open_can(spec));
  rig::sim::serve::PublisherOptions po;
  po.rate_hz = 2000;
  po.time_scale = 10;
  po.max_samples = 40000;  // 20 s simulated = 2 s wall
  rig::sim::serve::ImuPublisher pub(
      *server,
      [](double t) {
        rig::sim::serve::ImuIncrement inc;
        inc.t_s = t;
        inc.dv_mps = {0, 0, 9.8 / 2000};
        return inc;
      },
      po);
  pub.start();
  // WHEN the client reads until the publisher is done
  std::vector<ImuReading> buf(1024);
  uint64_t got = 0;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (got < po.max_samples && std::chrono::steady_clock::now() < end)
    got += src.read(buf, std::chrono::milliseconds(50));
  pub.stop();
  // THEN nothing is lost
  EXPECT_EQ(got, po.max_samples);
  EXPECT_EQ(src.counters().lost, 0u);
  EXPECT_EQ(src.counters().bad_checksum, 0u);
}

TEST(Socketcand, RefusedAndSilentServersGiveClearErrors) {
  const int port = test_port(3);
  try {
    open_can("socketcand:127.0.0.1:" + std::to_string(port) + ":can0");
    FAIL();
  } catch (const DriverError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot connect"), std::string::npos) << e.what();
  }
  // A TCP server that never greets: bounded wait, clear message.
  int lfd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(lfd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ::listen(lfd, 1);
  SocketcandOptions opt;
  opt.handshake_timeout = std::chrono::milliseconds(200);
  try {
    open_socketcand({"127.0.0.1", static_cast<uint16_t>(port), "can0"}, opt);
    FAIL();
  } catch (const DriverError& e) {
    EXPECT_NE(std::string(e.what()).find("no answer from the server within 200 ms"),
              std::string::npos)
        << e.what();
  }
  ::close(lfd);
  // A server with another bus: the open is refused by name.
  auto server =
      rig::sim::serve::open_can_server("socketcand:127.0.0.1:" + std::to_string(port) + ":can0");
  try {
    open_can("socketcand:127.0.0.1:" + std::to_string(port) + ":can7");
    FAIL();
  } catch (const DriverError& e) {
    EXPECT_NE(std::string(e.what()).find("open can7"), std::string::npos) << e.what();
  }
}
