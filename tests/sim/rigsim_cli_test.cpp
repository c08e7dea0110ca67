// The rigsim binary as a subprocess: a good run, and bad input -> exit 2
// with the key or path named.
#include <gtest/gtest.h>

#include "rig/proto/run_format.h"
#include "sim_test_util.h"

namespace rig::sim {
namespace {

using testing::run_command;
using testing::temp_dir;
using testing::write_text;

const std::string kRigsim = std::string(RIG_BIN_DIR) + "/rigsim";
const std::string kShort = " --align-s 5 --dwell-s 5 --rate-dps 10 --imu-rate-hz 50";

TEST(RigsimCli, RecordsARunWithTruthAndSummary) {
  const auto dir = temp_dir("cli");
  const auto r = run_command(kRigsim + " record --scenario paper --seed 3 -o " +
                             (dir / "run").string() + kShort + " --wrap-angles --no-noise");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("IMU samples"), std::string::npos);
  EXPECT_NE(r.output.find((dir / "run").string()), std::string::npos);
  const rig::Run run = read_run(dir / "run");
  EXPECT_EQ(run.steps.size(), 16u);
  EXPECT_DOUBLE_EQ(run.info.imu_rate_hz, 50.0);
  const Calibration truth = read_calibration(dir / "run" / "truth.json");
  EXPECT_EQ(truth.method, "truth");
  EXPECT_TRUE(truth.has_sigma);
  EXPECT_DOUBLE_EQ(truth.parameters.k[dKax], 200 * kPpm);
  std::filesystem::remove_all(dir);
}

TEST(RigsimCli, ScenarioFileWithUnknownKeyExits2NamingIt) {
  const auto dir = temp_dir("cli");
  write_text(dir / "bad.toml", "[imu]\nrate = 100\n");
  const auto r = run_command(kRigsim + " record --scenario " + (dir / "bad.toml").string() +
                             " -o " + (dir / "run").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("bad.toml:2: imu.rate is not a known key"), std::string::npos)
      << r.output;
  std::filesystem::remove_all(dir);
}

TEST(RigsimCli, NegativeRateExits2NamingTheKey) {
  const auto dir = temp_dir("cli");
  write_text(dir / "neg.toml", "[plan]\nrate_dps = -1.0\n");
  auto r = run_command(kRigsim + " record --scenario " + (dir / "neg.toml").string() + " -o " +
                       (dir / "run").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("plan.rate_dps"), std::string::npos) << r.output;
  r = run_command(kRigsim + " record -o " + (dir / "run").string() + " --rate-dps -2");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--rate-dps"), std::string::npos) << r.output;
  std::filesystem::remove_all(dir);
}

// GIVEN a scenario with dwell_s = 1e16 (the emulator used to run for ever),
//       --align-s 1e9, or a plan file rotating at 1e-300 deg/s
// WHEN rigsim record runs
// THEN it exits 2 at once naming the key and the bound, writing nothing
TEST(RigsimCli, AbsurdTimesExit2NamingTheKey) {
  const auto dir = temp_dir("cli");
  write_text(dir / "long.toml", "[plan]\ndwell_s = 1e16\n");
  auto r = run_command(kRigsim + " record --scenario " + (dir / "long.toml").string() + " -o " +
                       (dir / "run").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("plan.dwell_s = 1e+16 s is absurd"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "run" / "imu.csv"));
  r = run_command(kRigsim + " record -o " + (dir / "run").string() + " --align-s 1e9");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("plan.align_s = 1e+09 s is absurd"), std::string::npos) << r.output;
  write_text(dir / "slow-plan.toml",
             "[[position]]\n[[position.rotation]]\nangle_deg = 90\nrate_dps = 1e-300\n");
  write_text(dir / "slow.toml", "[plan]\nfile = \"" + (dir / "slow-plan.toml").string() + "\"\n");
  r = run_command(kRigsim + " record --scenario " + (dir / "slow.toml").string() + " -o " +
                  (dir / "run").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("plan position 1 rotation rate_dps = 1e-300"), std::string::npos)
      << r.output;
  std::filesystem::remove_all(dir);
}

TEST(RigsimCli, ImuRateOutOfRangeExits2NamingIt) {
  const auto dir = temp_dir("cli");
  auto r = run_command(kRigsim + " record -o " + (dir / "run").string() + " --imu-rate-hz 5000");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--imu-rate-hz"), std::string::npos) << r.output;
  write_text(dir / "slow.toml", "[imu]\nrate_hz = 20\n");
  r = run_command(kRigsim + " record --scenario " + (dir / "slow.toml").string() + " -o " +
                  (dir / "run").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("imu.rate_hz = 20 is out of range"), std::string::npos) << r.output;
  std::filesystem::remove_all(dir);
}

TEST(RigsimCli, UnwritableOutputExits2NamingThePath) {
  const auto dir = temp_dir("cli");
  write_text(dir / "afile", "x");
  const std::string out = (dir / "afile" / "run").string();  // below a regular file
  const auto r = run_command(kRigsim + " record -o " + out + kShort);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(out), std::string::npos) << r.output;
  std::filesystem::remove_all(dir);
}

TEST(RigsimCli, MissingScenarioFileExits2NamingIt) {
  const auto r = run_command(kRigsim + " record --scenario /no/such.toml -o /tmp/never");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("/no/such.toml"), std::string::npos) << r.output;
}

// GIVEN a scenario ([plan] align_s = dwell_s = 20) running tests/data/timed-plan.toml
// WHEN rigsim record runs it
// THEN steps.csv's windows have the plan's lengths where it gives them and
//      the scenario's elsewhere, and static.csv holds the two static
//      windows: the first ends where step 1's alignment starts, the last
//      after the last dwell; the run reads back whole
TEST(RigsimCli, RecordsAPlansOwnWindowsAndItsStaticWindows) {
  const auto dir = temp_dir("cli");
  write_text(dir / "s.toml", "[imu]\nrate_hz = 50\n[plan]\nfile = \"" RIG_TEST_DATA_DIR
                             "/timed-plan.toml\"\nalign_s = 20\ndwell_s = 20\nrate_dps = 10\n");
  const auto r = run_command(kRigsim + " record --scenario " + (dir / "s.toml").string() + " -o " +
                             (dir / "run").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const rig::Run run = read_run(dir / "run");
  ASSERT_EQ(run.steps.size(), 3u);
  const auto& st = run.steps;
  EXPECT_NEAR(st[0].rotate_start_s - st[0].align_start_s, 7.0, 1e-9);  // plan top level
  EXPECT_NEAR(st[0].dwell_end_s - st[0].rotate_end_s, 5.0, 1e-9);      // rotation's own
  EXPECT_NEAR(st[1].dwell_end_s - st[1].rotate_end_s, 20.0, 1e-9);     // scenario's
  EXPECT_NEAR(st[2].rotate_start_s - st[2].align_start_s, 6.0, 1e-9);  // position's own
  EXPECT_NEAR(st[2].dwell_end_s - st[2].rotate_end_s, 9.0, 1e-9);
  ASSERT_EQ(run.static_windows.size(), 2u);
  EXPECT_NEAR(run.static_windows[0].end_s - run.static_windows[0].start_s, 30.0, 1e-9);
  EXPECT_EQ(run.static_windows[0].end_s, st[0].align_start_s);
  EXPECT_NEAR(run.static_windows[1].end_s - run.static_windows[1].start_s, 12.0, 1e-9);
  EXPECT_GE(run.static_windows[1].start_s, st[2].dwell_end_s);
  EXPECT_GE(run.imu.back().t_s, run.static_windows[1].end_s);
  EXPECT_LT(run.imu.back().t_s, run.static_windows[1].end_s + 0.05);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace rig::sim
