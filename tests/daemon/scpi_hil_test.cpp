// Hardware-in-loop over SCPI: rigsim serve with its turntable answering the
// command tree of proto/scpi-turntable.md on loopback TCP and the IMU on
// socketcand, rigd and rigctl as separate processes, time scale 100, 20 s
// windows, 100 Hz IMU. Then an e-stop from the table mid-run.
#include <cmath>
#include <regex>

#include "hil_util.h"
#include "rig/proto/run_format.h"

namespace rig::daemon::test {
namespace {

/// The rig of daemon_test_util.h with its turntable on SCPI over loopback TCP.
struct ScpiRig : RigFixture {
  explicit ScpiRig(const std::string& tag) : RigFixture(tag) {
    turntable_spec = "scpi-tcp:127.0.0.1:" + std::to_string(modbus_port);
  }
};

// GIVEN the emulated rig with the paper's Table 2 errors, its turntable on SCPI
// WHEN rigctl starts the 16-step plan and watches it
// THEN the watch exits 0 and every parameter of the systematic calibration
//      is within 4.5 sigma of the emulator's truth
TEST(ScpiHil, FullPlanCalibratesWithinSigma) {
  ScpiRig rig("scpi-hil-full");
  rig.start_emulator();
  rig.start_rigd();
  ASSERT_TRUE(rig.wait_ready()) << rig.rigd->output() << rig.emulator->output();
  EXPECT_NE(rig.rigd->output().find("RIGSIM-SCPI-3"), std::string::npos) << rig.rigd->output();
  const FullPlanResult r = run_full_plan_within_sigma(rig, 150s);
  rig.rigd->signal(SIGTERM);
  rig.rigd->wait(10s);
  rig.emulator->signal(SIGTERM);
  ASSERT_EQ(rig.emulator->wait(10s), 0);
  std::smatch m;
  const std::string elog = rig.emulator->output();
  ASSERT_TRUE(std::regex_search(elog, m, std::regex(R"(SCPI table: ([0-9]+) lines)"))) << elog;
  std::printf("SCPI HIL full plan: %.1f s wall, worst |z| %.2f, %s SCPI lines; z: %s\n", r.wall_s,
              r.worst_z, m[1].str().c_str(), r.terms.c_str());
}

// GIVEN a run in progress over SCPI
// WHEN the table's own e-stop asserts mid-run
// THEN the run aborts with "estop" and its data are kept
TEST(ScpiHil, TableEstopAbortsTheRun) {
  ScpiRig rig("scpi-hil-estop");
  rig.start_emulator({"--turntable-fault", "estop@700"});
  rig.start_rigd();
  ASSERT_TRUE(rig.wait_ready()) << rig.rigd->output();
  Process watch({bin("rigctl"), "--socket", rig.socket().string(), "start", "--watch"},
                rig.dir / "watch.out");
  const auto wrc = watch.wait(120s);
  ASSERT_TRUE(wrc.has_value());
  EXPECT_EQ(*wrc, 3) << watch.output();
  const fs::path dir = rig.runs() / newest_run_id(rig.runs());
  const json oc = final_outcome(dir);
  EXPECT_EQ(oc["state"], "aborted");
  EXPECT_NE(oc["reason"].get<std::string>().find("estop"), std::string::npos) << oc;
  const rig::Run rec = read_run(dir);
  EXPECT_GE(rec.steps.size(), 1u);
}

}  // namespace
}  // namespace rig::daemon::test
