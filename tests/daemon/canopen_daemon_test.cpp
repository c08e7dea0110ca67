// rigd with a CANopen turntable, the fast cases: configuration errors and
// start-up failures are clear (no run needed). Loopback only.
#include "canopen_rig.h"

namespace rig::daemon::test {
namespace {

// GIVEN a config whose canopen turntable has a node id out of range
// WHEN rigd --check reads it
// THEN it exits 2 naming the key, the axis and the allowed range
TEST(CanopenDaemon, CheckNamesABadNodeId) {
  CanopenRig rig("co-check");
  rig.nodes = "outer=1,middle=2,inner=300";
  rig.write_canopen_config();
  auto [rc, out] = run({bin("rigd"), "--config", rig.config().string(), "--check"}, rig.dir);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("turntable"), std::string::npos) << out;
  EXPECT_NE(out.find("node id \"300\" of the inner axis is not a number in 1..127"),
            std::string::npos)
      << out;
  rig.nodes = "outer=1,middle=2,inner=3";
  rig.write_canopen_config();
  std::tie(rc, out) = run({bin("rigd"), "--config", rig.config().string(), "--check"}, rig.dir);
  EXPECT_EQ(rc, 0) << out;
}

// GIVEN the emulated drives on nodes 1, 2, 3 and rigd configured with the
//       inner axis on node 9 (nobody there)
// WHEN rigd starts
// THEN it stays "waiting for the rig" with an error naming node 9, the
//      inner axis and the SDO object that went unanswered
TEST(CanopenDaemon, SdoTimeoutAtStartupNamesNodeAndObject) {
  CanopenRig rig("co-sdo");
  rig.time_scale = 20;
  rig.nodes = "outer=1,middle=2,inner=9";
  rig.start_canopen_emulator();
  rig.write_canopen_config();
  rig.start_rigd();
  std::string err;
  const auto end = std::chrono::steady_clock::now() + 20s;
  while (std::chrono::steady_clock::now() < end) {
    auto c = LineClient::unix_socket(rig.socket());
    if (c.ok()) {
      c.read();
      const json s = c.request({{"cmd", "status"}});
      if (s.is_object()) {
        EXPECT_FALSE(s["rig"].value("ready", true));
        err = s["rig"].value("error", "");
        if (err.find("SDO") != std::string::npos) break;
      }
    }
    std::this_thread::sleep_for(100ms);
  }
  EXPECT_NE(err.find("node 9 (inner axis): SDO upload 0x1000:00 (device type): no response "
                     "within 300 ms"),
            std::string::npos)
      << err << "\n"
      << rig.rigd->output();
  EXPECT_NE(rig.rigd->output().find("rig not ready: turntable not answering"), std::string::npos);
}

}  // namespace
}  // namespace rig::daemon::test
