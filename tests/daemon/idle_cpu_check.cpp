// A check, not a unit test (ctest label slow, Release tree only): rigd idle
// with the rig connected — the emulator at time scale 1, a 200 Hz IMU, the
// shipped example's poll period — uses under 2 % of one core averaged over
// 60 s (issue 18, finding 5; before: 2.4 % at time scale 1, 45 % at 200).
// Prints the measured share.
#include <unistd.h>

#include <algorithm>

#include "daemon_test_util.h"

namespace rig::daemon::test {
namespace {

/// utime + stime of `pid` in seconds (/proc/PID/stat fields 14 and 15).
double cpu_s(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string stat;
  std::getline(in, stat);
  std::istringstream rest(stat.substr(stat.rfind(')') + 2));  // after "(comm) "
  std::string field;
  unsigned long long utime = 0, stime = 0;
  for (int i = 3; i <= 15 && rest >> field; ++i) {
    if (i == 14) utime = std::stoull(field);
    if (i == 15) stime = std::stoull(field);
  }
  return static_cast<double>(utime + stime) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

TEST(IdleCpu, RigdIdleWithTheRigConnectedUsesUnderTwoPercentOfACore) {
  RigFixture rig("idle-cpu");
  rig.time_scale = 1;
  rig.imu_rate_hz = 200;
  {
    std::ofstream o(rig.config());
    o << "[rig]\nturntable = \"modbus-tcp:127.0.0.1:" << rig.modbus_port << "\"\n"
      << "imu = \"socketcand:127.0.0.1:" << rig.can_port << ":can0\"\n"
      << "imu_rate_hz = 200\n"
      << "[storage]\ndir = \"" << rig.runs().string() << "\"\n"
      << "[control]\nunix = \"" << rig.socket().string() << "\"\n";
  }
  rig.start_emulator();
  rig.start_rigd();
  ASSERT_TRUE(rig.wait_ready(30s)) << rig.rigd->output();
  std::this_thread::sleep_for(5s);  // past start-up
  const pid_t pid = rig.rigd->pid();
  const double c0 = cpu_s(pid);
  const auto w0 = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(60s);
  const double used = cpu_s(pid) - c0;
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  const double percent = 100.0 * used / wall;
  std::printf(
      "rigd idle, rig connected (time scale 1, 200 Hz IMU): %.2f %% of one core over "
      "%.0f s (%.2f s CPU)\n",
      percent, wall, used);
  EXPECT_LT(percent, 2.0) << rig.rigd->output();
  ASSERT_TRUE(rig.rigd->running()) << rig.rigd->output();
  // Idle means no flood either: a handful of lines after start-up.
  const std::string log = rig.rigd->output();
  EXPECT_LT(std::count(log.begin(), log.end(), '\n'), 30) << log;
}

}  // namespace
}  // namespace rig::daemon::test
