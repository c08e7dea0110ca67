// The sd_notify protocol as systemd sees it: a datagram socket named by
// NOTIFY_SOCKET receives READY=1 once rigd listens and the rig answers,
// STATUS= lines, and WATCHDOG=1 pings at half of WATCHDOG_USEC.
#include <sys/socket.h>
#include <sys/un.h>

#include "daemon_test_util.h"

namespace rig::daemon::test {
namespace {

TEST(Notify, ReadyStatusAndWatchdogDatagrams) {
  RigFixture rig("notify");
  const fs::path sock = rig.dir / "notify.sock";
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, sock.c_str(), sizeof a.sun_path - 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  timeval tv{0, 100000};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);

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

}  // namespace
}  // namespace rig::daemon::test
