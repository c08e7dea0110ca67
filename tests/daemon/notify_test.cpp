// The sd_notify protocol as systemd sees it: a datagram socket named by
// NOTIFY_SOCKET receives READY=1 once rigd listens (with or without the
// rig), STATUS= lines, and WATCHDOG=1 pings at half of WATCHDOG_USEC.
#include <sys/socket.h>
#include <sys/un.h>

#include "daemon_test_util.h"

namespace rig::daemon::test {
namespace {

/// The next datagram within `timeout` that contains `what`; "" if none.
/// Every datagram received is appended to `got`.
std::string wait_datagram(int fd, const std::string& what, std::chrono::milliseconds timeout,
                          std::string& got) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    char b[4096];
    const ssize_t n = ::recv(fd, b, sizeof b, 0);
    if (n <= 0) continue;
    const std::string m(b, static_cast<size_t>(n));
    got += m + " | ";
    if (m.find(what) != std::string::npos) return m;
  }
  return "";
}

TEST(Notify, ReadyStatusAndWatchdogDatagrams) {
  RigFixture rig("notify");
  const fs::path sock = rig.dir / "notify.sock";
  const int fd = bind_datagram_socket(sock);

  rig.start_emulator();
  rig.start_rigd({"NOTIFY_SOCKET=" + sock.string(), "WATCHDOG_USEC=200000"});
  std::vector<std::string> got;
  bool ready = false, status = false;
  int watchdog = 0;
  const auto end = std::chrono::steady_clock::now() + 15s;
  while (std::chrono::steady_clock::now() < end && !(ready && status && watchdog >= 3)) {
    char b[4096];
    const ssize_t n = ::recv(fd, b, sizeof b, 0);
    if (n <= 0) continue;
    const std::string m(b, static_cast<size_t>(n));
    got.push_back(m);
    if (m.find("READY=1") != std::string::npos) {
      ready = true;
      // READY only once the control socket answers.
      EXPECT_TRUE(fs::exists(rig.socket()));
    }
    if (m.find("STATUS=") != std::string::npos) status = true;
    if (m == "WATCHDOG=1") ++watchdog;
  }
  ::close(fd);
  std::string all;
  for (const auto& m : got) all += m + " | ";
  EXPECT_TRUE(ready) << all;
  EXPECT_TRUE(status) << all;
  EXPECT_GE(watchdog, 3) << all;
}

// GIVEN the rig off (nothing listens on the configured turntable and IMU ports)
// WHEN rigd starts under a notify socket
// THEN READY=1 comes within a couple of seconds with STATUS "waiting for
//      the rig: turntable not answering: ..." (before: no READY until the
//      rig answered, so systemd timed the start out), the log has one line
//      for the rig being down and no "gave up after N attempts";
//      AND WHEN the emulator starts, STATUS becomes "idle" (ready)
TEST(Notify, ReadyWithoutTheRigWaitingStatusThenIdleWhenItAnswers) {
  RigFixture rig("notify-norig");
  const int fd = bind_datagram_socket(rig.dir / "notify.sock");
  const auto t0 = std::chrono::steady_clock::now();
  rig.start_rigd({"NOTIFY_SOCKET=" + (rig.dir / "notify.sock").string()});
  std::string got;
  const std::string ready = wait_datagram(fd, "READY=1", 5s, got);
  const double ready_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_FALSE(ready.empty()) << got << rig.rigd->output();
  EXPECT_LT(ready_s, 3.0) << got;
  EXPECT_NE(ready.find("STATUS=waiting for the rig"), std::string::npos) << ready;
  const std::string waiting = wait_datagram(fd, "turntable not answering", 5s, got);
  EXPECT_NE(waiting.find("STATUS=waiting for the rig: turntable not answering: modbus-tcp"),
            std::string::npos)
      << got;
  // The connector retries every 2 s: several attempts, one line.
  std::this_thread::sleep_for(5s);
  const std::string log = rig.rigd->output();
  EXPECT_EQ(log.find("gave up after"), std::string::npos) << log;
  size_t down_lines = 0;
  for (size_t p = log.find("rig not ready"); p != std::string::npos;
       p = log.find("rig not ready", p + 1))
    ++down_lines;
  EXPECT_EQ(down_lines, 1u) << log;
  // The control socket answers meanwhile.
  const json st = rig.request({{"cmd", "status"}});
  EXPECT_FALSE(st["rig"].value("ready", true)) << st.dump();

  rig.start_emulator();
  const std::string idle = wait_datagram(fd, "STATUS=idle", 20s, got);
  EXPECT_FALSE(idle.empty()) << got << rig.rigd->output();
  EXPECT_TRUE(rig.wait_ready(5s)) << rig.rigd->output();
  EXPECT_NE(rig.rigd->output().find("rig ready: every link answers"), std::string::npos)
      << rig.rigd->output();
  ::close(fd);
}

}  // namespace
}  // namespace rig::daemon::test
