// Hardware-in-loop over SCPI: rigsim serve with its turntable answering the
// command tree of proto/scpi-turntable.md on loopback TCP and the IMU on
// socketcand, rigd and rigctl as separate processes, time scale 100, 20 s
// windows, 100 Hz IMU. Then an e-stop from the table mid-run.
#include <cmath>
#include <regex>

#include "canopen_rig.h"  // newest_run_id, wait_outcome, expect_terms_within_sigma
#include "rig/calib/run_format.h"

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
  const auto t0 = std::chrono::steady_clock::now();
  auto [rc, out] = rig.rigctl({"start"});
  ASSERT_EQ(rc, 0) << out;
  std::tie(rc, out) = rig.rigctl({"watch"}, 150s);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(rc, 0) << out << rig.rigd->output();
  EXPECT_NE(out.find("step 16/16"), std::string::npos) << out;
  EXPECT_NE(out.find("completed"), std::string::npos) << out;

  const fs::path dir = rig.runs() / newest_run_id(rig.runs());
  for (int i = 0; i < 300 && !fs::exists(dir / "calibration.json"); ++i)
    std::this_thread::sleep_for(20ms);
  const rig::Run rec = read_run(dir);
  EXPECT_EQ(rec.steps.size(), 16u);
  EXPECT_GT(rec.table.size(), 100u);
  const Calibration cal = read_calibration(dir / "calibration.json");
  const Calibration truth = read_calibration(rig.dir / "truth.json");
  ASSERT_TRUE(cal.has_sigma);
  std::string terms;
  const double worst_z = expect_terms_within_sigma(cal, truth, 4.5, &terms);
  const json oc = json::parse(slurp(dir / "outcome.json"));
  EXPECT_EQ(oc["state"], "completed");
  EXPECT_EQ(oc["stream"]["gaps"], 0);
  rig.rigd->signal(SIGTERM);
  rig.rigd->wait(10s);
  rig.emulator->signal(SIGTERM);
  ASSERT_EQ(rig.emulator->wait(10s), 0);
  std::smatch m;
  const std::string elog = rig.emulator->output();
  ASSERT_TRUE(std::regex_search(elog, m, std::regex(R"(SCPI table: ([0-9]+) lines)"))) << elog;
  std::printf("SCPI HIL full plan: %.1f s wall, worst |z| %.2f, %s SCPI lines; z: %s\n", wall,
              worst_z, m[1].str().c_str(), terms.c_str());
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
  const json oc = wait_outcome(dir);
  EXPECT_EQ(oc["state"], "aborted");
  EXPECT_NE(oc["reason"].get<std::string>().find("estop"), std::string::npos) << oc;
  const rig::Run rec = read_run(dir);
  EXPECT_GE(rec.steps.size(), 1u);
}

}  // namespace
}  // namespace rig::daemon::test
