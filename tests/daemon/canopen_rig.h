// The emulated rig with its turntable as three CiA 402 drives on CANopen:
// `rigsim serve --turntable canopen:socketcand:...` sharing one socketcand
// bus with the IMU, and rigd configured for it. Loopback only.
#pragma once

#include "daemon_test_util.h"

namespace rig::daemon::test {

struct CanopenRig : RigFixture {
  std::string nodes = "outer=1,middle=2,inner=3";         ///< rigd's node list
  std::string served_nodes = "outer=1,middle=2,inner=3";  ///< the emulator's
  explicit CanopenRig(const std::string& tag) : RigFixture(tag) {}

  std::string bus() const { return "socketcand:127.0.0.1:" + std::to_string(can_port) + ":can0"; }
  void start_canopen_emulator(const std::vector<std::string>& extra = {}) {
    std::vector<std::string> a = {bin("rigsim"),  "serve",
                                  "--scenario",   "paper",
                                  "--turntable",  "canopen:" + bus() + ":" + served_nodes,
                                  "--imu",        bus(),
                                  "--time-scale", std::to_string(time_scale),
                                  "--imu-rate",   std::to_string(imu_rate_hz),
                                  "--truth-out",  (dir / "truth.json").string()};
    a.insert(a.end(), extra.begin(), extra.end());
    emulator = std::make_unique<Process>(a, dir / "emulator.log");
    for (int i = 0; i < 200 && !fs::exists(dir / "truth.json"); ++i)
      std::this_thread::sleep_for(10ms);
  }
  void write_canopen_config() {
    std::ofstream o(config());
    o << "[rig]\nturntable = \"canopen:" << bus() << ":" << nodes << "\"\n"
      << "imu = \"" << bus() << "\"\n"
      << "gpio = \"emulated\"\nimu_rate_hz = " << imu_rate_hz << "\n"
      << "table_poll_s = 0.005\npreflight_s = 2\n"
      << rig_extra << "[site]\nlatitude_deg = 45.0\ngravity_mps2 = 9.8\nearth_rate_dph = 15.04107\n"
      << "[plan]\nalign_s = 20\ndwell_s = 20\nrate_dps = 1\naccel_dps2 = 5\nmove_rate_dps = 10\n"
      << plan_extra << "[storage]\ndir = \"" << runs().string() << "\"\n"
      << "[control]\nunix = \"" << socket().string() << "\"\n";
  }
};

inline std::string newest_run_id(const fs::path& runs) {
  std::string best;
  for (const auto& e : fs::directory_iterator(runs))
    if (e.is_directory() && e.path().filename().string() > best) best = e.path().filename();
  return best;
}

}  // namespace rig::daemon::test
