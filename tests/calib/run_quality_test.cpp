// Outlier samples, cut-short step lists and the quality gate of
// `rigcal solve` (calib/run_quality.h): a wrong or useless result never
// leaves with exit code 0.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "rig/calib/run_quality.h"
#include "rig/calib/systematic_solver.h"
#include "synthetic_run.h"
#include "test_util.h"

using namespace rig;
namespace fs = std::filesystem;

namespace {

/// The paper plan on the synthetic generator: 50 Hz, 20 s windows, the
/// paper's errors and a noise well above rounding.
rig::Run noisy_paper_run(unsigned seed = 3) {
  test::SyntheticConfig cfg;
  cfg.align_s = cfg.dwell_s = 20;
  cfg.errors = test::paper_errors();
  cfg.accel_noise_1s = 10 * kMicroG;
  cfg.gyro_noise_1s = 0.01 * kDegPerHour;
  cfg.seed = seed;
  return test::make_synthetic_run(cfg, test::paper_plan_positions());
}

fs::path write_run(const rig::Run& run, const std::string& name) {
  const fs::path dir = test::temp_dir(name);
  test::write_run(run, dir);
  return dir;
}

/// Index of the sample in the middle of step k's dwell.
size_t mid_dwell_index(const rig::Run& run, int k) {
  const StepWindow& w = run.steps[k];
  const double t = 0.5 * (w.rotate_end_s + w.dwell_end_s);
  size_t i = 0;
  while (run.imu[i].t_s < t) ++i;
  return i;
}

std::string rigcal(const std::string& args, int& exit_code) {
  const auto r = test::run_command(std::string(RIG_BIN_DIR) + "/rigcal " + args);
  exit_code = r.exit_code;
  return r.output;
}

}  // namespace

TEST(Outliers, HonestNoisyRunHasNone) {
  const rig::Run run = noisy_paper_run();
  const auto o = find_imu_outliers(run);
  EXPECT_TRUE(o.empty()) << describe_outlier(run, o.front());
}

TEST(Outliers, CoarselyQuantisedIncrementsHaveNone) {
  // GIVEN the noisy run as a 16-bit IMU sends it (issue 16's ACME layout:
  // 0.0005 g and 0.01 deg/s steps, residuals carried), so that at rest most
  // samples of a window are the same step and the rest one step off; the
  // rates dv / dt then differ by dt's rounding (1e-16 relative) too
  rig::Run run = noisy_paper_run();
  const double dt = 1.0 / run.info.imu_rate_hz;
  const double step_dv = 0.0005 * 9.80665 * dt, step_th = 0.01 * kDeg * dt;
  Vec3 res_dv = Vec3::Zero(), res_th = Vec3::Zero();
  for (auto& smp : run.imu)
    for (int a = 0; a < 3; ++a) {
      const double v = smp.dv_b[a] + res_dv[a], t = smp.dtheta_b[a] + res_th[a];
      smp.dv_b[a] = std::round(v / step_dv) * step_dv;
      smp.dtheta_b[a] = std::round(t / step_th) * step_th;
      res_dv[a] = v - smp.dv_b[a];
      res_th[a] = t - smp.dtheta_b[a];
    }
  // THEN a sample one step from the median is no outlier
  const auto o = find_imu_outliers(run);
  EXPECT_TRUE(o.empty()) << o.size() << " outliers, first " << describe_outlier(run, o.front());
}

TEST(Outliers, ImpossibleAndRobustOutliersAreListedByLine) {
  // GIVEN one impossible dv_z, one dtheta of 1e300 and a small accelerometer
  //       spike (50 noise sigma, 5 ug over 1 s) in dwells
  rig::Run run = noisy_paper_run();
  const size_t a = mid_dwell_index(run, 2), b = mid_dwell_index(run, 7),
               c = mid_dwell_index(run, 11);
  const Vec3 dv_c = run.imu[c].dv_b;
  run.imu[a].dv_b.z() = 1e5;
  run.imu[b].dtheta_b.x() = 1e300;
  run.imu[c].dv_b.x() += 50 * 10 * kMicroG * std::sqrt(0.02);
  // WHEN the detector runs
  const auto o = find_imu_outliers(run);
  // THEN exactly those three are named with their imu.csv line (header = 1)
  ASSERT_EQ(o.size(), 3u);
  EXPECT_EQ(o[0].index, a);
  EXPECT_EQ(o[1].index, b);
  EXPECT_EQ(o[2].index, c);
  EXPECT_NE(describe_outlier(run, o[0]).find("imu.csv:" + std::to_string(a + 2) + ": dv_z_mps"),
            std::string::npos)
      << describe_outlier(run, o[0]);
  EXPECT_NE(describe_outlier(run, o[1]).find("imu.csv:" + std::to_string(b + 2) + ": dtheta_x"),
            std::string::npos)
      << describe_outlier(run, o[1]);
  EXPECT_NE(describe_outlier(run, o[2]).find("robust sigma"), std::string::npos)
      << describe_outlier(run, o[2]);
  // AND replacing them by the neighbours' mean restores the sample to the noise level
  replace_imu_outliers(run, o);
  EXPECT_LT((run.imu[c].dv_b - dv_c).norm(), 5 * 10 * kMicroG * std::sqrt(0.02));
  EXPECT_TRUE(find_imu_outliers(run).empty());
}

TEST(Outliers, BlankLinesKeepLineNumbersTrue) {
  rig::Run run = noisy_paper_run();
  const size_t a = mid_dwell_index(run, 1);
  run.imu[a].dv_b.y() = -3e3;
  const fs::path dir = write_run(run, "outlier-blank");
  // A blank line before line 10: the reader skips it; later samples move down one line.
  std::string text = test::read_text(dir / "imu.csv");
  size_t pos = 0;
  for (int i = 0; i < 9; ++i) pos = text.find('\n', pos) + 1;
  text.insert(pos, "\n");
  test::write_text(dir / "imu.csv", text);
  const rig::Run back = read_run(dir);
  const auto o = find_imu_outliers(back);
  ASSERT_EQ(o.size(), 1u);
  EXPECT_NE(describe_outlier(back, o[0]).find("imu.csv:" + std::to_string(a + 3) + ":"),
            std::string::npos)
      << describe_outlier(back, o[0]);
}

TEST(RunFormat, StepsCutShortAreRefused) {
  // GIVEN a 16-step run whose steps.csv lost its last 8 rows
  const fs::path dir = write_run(noisy_paper_run(), "steps-cut");
  std::string steps = test::read_text(dir / "steps.csv");
  size_t pos = 0;
  for (int i = 0; i < 9; ++i) pos = steps.find('\n', pos) + 1;  // header + 8 rows
  test::write_text(dir / "steps.csv", steps.substr(0, pos));
  // THEN the reader says steps.csv is incomplete
  const std::string e = test::input_error_of([&] { read_run(dir); });
  EXPECT_NE(e.find("steps.csv: 8 steps end at"), std::string::npos) << e;
}

TEST(RunFormat, CalibrationWithWrongTypesIsAnInputError) {
  const fs::path dir = test::temp_dir("caltypes");
  Calibration c;
  c.method = "systematic";
  write_calibration(dir / "c.json", c);
  std::string text = test::read_text(dir / "c.json");
  text.replace(text.find("\"systematic\""), 12, "5");
  test::write_text(dir / "c.json", text);
  std::string e = test::input_error_of([&] { read_calibration(dir / "c.json"); });
  EXPECT_NE(e.find("c.json: \"method\" must be a string"), std::string::npos) << e;
  test::write_text(dir / "d.json", R"({"format":"rig-calibration/1","parameters":{"dKax":1e400}})");
  e = test::input_error_of([&] { read_calibration(dir / "d.json"); });
  EXPECT_NE(e.find("not valid JSON (number overflow"), std::string::npos) << e;
}

TEST(RunFormat, ForcedCalibrationRoundTrips) {
  const fs::path dir = test::temp_dir("calforced");
  Calibration c;
  c.method = "systematic";
  c.forced = true;
  c.reason = "not converged";
  write_calibration(dir / "c.json", c);
  const Calibration back = read_calibration(dir / "c.json");
  EXPECT_TRUE(back.forced);
  EXPECT_EQ(back.reason, "not converged");
  EXPECT_FALSE(read_calibration(dir / "c.json").reason.empty());
}

// The CLI: exit 0 only for a result fit to use.
TEST(RigcalSolve, HonestRunConvergesExitsZeroAndWrites) {
  const fs::path dir = write_run(noisy_paper_run(), "solve-honest");
  int rc = -1;
  const std::string out =
      rigcal("solve -q " + dir.string() + " -o " + (dir / "c.json").string(), rc);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_FALSE(read_calibration(dir / "c.json").forced);
}

TEST(RigcalSolve, OutliersExitThreeWithLinesAndWriteNothingUnlessForced) {
  // GIVEN a run with dv_z = 1e5 in one row and dtheta_x = 1e300 in another
  rig::Run run = noisy_paper_run();
  const size_t a = mid_dwell_index(run, 4), b = mid_dwell_index(run, 9);
  run.imu[a].dv_b.z() = 1e5;
  run.imu[b].dtheta_b.x() = 1e300;
  const fs::path dir = write_run(run, "solve-outliers");
  const fs::path cal = dir / "c.json";
  // WHEN solved THEN exit 3, both lines named, nothing written
  int rc = -1;
  std::string out = rigcal("solve -q " + dir.string() + " -o " + cal.string(), rc);
  EXPECT_EQ(rc, 3) << out;
  EXPECT_NE(out.find("imu.csv:" + std::to_string(a + 2) + ": dv_z_mps"), std::string::npos) << out;
  EXPECT_NE(out.find("imu.csv:" + std::to_string(b + 2) + ": dtheta_x_rad"), std::string::npos)
      << out;
  EXPECT_EQ(out.find("parallel to gravity"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(cal));
  // WHEN forced THEN written, marked forced with the reason and the outliers
  out = rigcal("solve -q --force " + dir.string() + " -o " + cal.string(), rc);
  EXPECT_EQ(rc, 0) << out;
  const Calibration c = read_calibration(cal);
  EXPECT_TRUE(c.forced);
  EXPECT_NE(c.reason.find("2 outlier IMU sample(s)"), std::string::npos) << c.reason;
  const auto j = nlohmann::json::parse(test::read_text(cal));
  ASSERT_EQ(j["outliers"].size(), 2u) << j["outliers"];
  // The replaced samples leave the result as good as the clean run's.
  const SystematicResult clean = solve_systematic(noisy_paper_run());
  for (int i = 0; i < kNumParams; ++i)
    EXPECT_NEAR(c.parameters.k[i], clean.estimate.k[i], 0.1 * clean.sigma[i]) << kParamNames[i];
}

// GIVEN one step on (10, 40] s and flagged runs of samples around it
// THEN only the unfit bits that reach into the step are named: a sample at
//      t_s covers (t_s - period, t_s], so one ending at 10 s is before it
//      and one at 40 s is in it; temperature and clock bits never are
TEST(UnfitImuSamples, OnlyUnfitFlagsInsideAStepAreNamed) {
  rig::Run run;
  run.info.imu_rate_hz = 100;
  run.steps = {StepWindow{1, 10.0, 20.0, 30.0, 40.0}};
  run.imu_status_from = "imu_status.csv";
  run.imu_status = {{5.0, 10.0, 64, 501, 2},    // warm-up up to the step's start
                    {12.0, 12.5, 48, 51, 3},    // temperature, clock: not unfit
                    {20.0, 20.1, 4, 11, 4},     // saturated in the turn
                    {40.0, 40.0, 2, 1, 5},      // accelerometer fault, the last sample
                    {40.01, 41.0, 1, 100, 6}};  // after the step
  const auto unfit = find_unfit_imu_samples(run);
  ASSERT_EQ(unfit.size(), 2u);
  EXPECT_EQ(unfit[0],
            "imu_status.csv:4: the IMU flagged 11 sample(s) gyro saturated at 20.000-20.100 s, "
            "in step 1 (10.000-40.000 s): data the IMU itself marks unfit");
  EXPECT_NE(unfit[1].find("imu_status.csv:5: the IMU flagged 1 sample(s) accelerometer fault at "
                          "40.000 s, in step 1"),
            std::string::npos)
      << unfit[1];
  run.steps.push_back(StepWindow{2, 40.0, 50.0, 60.0, 70.0});  // aligns on step 1's dwell
  run.imu_status = {{35.0, 45.0, 8, 1001, 2}};
  const auto both = find_unfit_imu_samples(run);
  ASSERT_EQ(both.size(), 1u);
  EXPECT_NE(both[0].find("accelerometer saturated at 35.000-45.000 s, in steps 1-2 "
                         "(10.000-70.000 s)"),
            std::string::npos)
      << both[0];
  run.imu_status = {{12.0, 12.5, 0x53, 51, 0}};  // both faults, temperature, warm-up
  run.imu_status_from = "bus.log";
  const auto cap = find_unfit_imu_samples(run);
  ASSERT_EQ(cap.size(), 1u);
  EXPECT_NE(cap[0].find("bus.log: the IMU flagged 51 sample(s) gyro fault, accelerometer fault, "
                        "warm-up at 12.000-12.500 s"),
            std::string::npos)
      << cap[0];
}

// GIVEN the honest run with imu_status.csv: the temperature bit in step 2's
//       dwell and a gyro fault in step 6's dwell (step 7's alignment); and
//       an outlier in step 10
// WHEN solved
// THEN rigcal names the fault by its line and both findings, exits 3 and
//      writes nothing; forced, it writes the calibration marked forced and
//      lists the fault
TEST(RigcalSolve, SamplesTheImuFlagsUnfitExitThreeUnlessForced) {
  rig::Run run = noisy_paper_run();
  run.imu[mid_dwell_index(run, 9)].dv_b.z() = 1e5;  // and an outlier: both are named
  const fs::path dir = write_run(run, "solve-unfit");
  const auto t = [&](size_t i) { return run.imu[i].t_s; };
  const size_t fault = mid_dwell_index(run, 5), temp = mid_dwell_index(run, 1);
  char text[256];
  std::snprintf(text, sizeof text,
                "start_s,end_s,status,samples\n"
                "%.17g,%.17g,16,1\n"  // temperature out of range: not unfit
                "%.17g,%.17g,1,3\n",  // gyro fault in step 6's dwell
                t(temp), t(temp), t(fault), t(fault + 2));
  test::write_text(dir / "imu_status.csv", text);
  const rig::Run back = read_run(dir);
  ASSERT_EQ(back.imu_status.size(), 2u);
  const auto unfit = find_unfit_imu_samples(back);
  ASSERT_EQ(unfit.size(), 1u);
  EXPECT_NE(unfit[0].find("imu_status.csv:3: the IMU flagged 3 sample(s) gyro fault at "),
            std::string::npos)
      << unfit[0];
  // Step 7 aligns on step 6's dwell: both hold the samples.
  EXPECT_NE(unfit[0].find("in steps 6-7 ("), std::string::npos) << unfit[0];

  const fs::path cal = dir / "c.json";
  int rc = -1;
  std::string out = rigcal("solve -q " + dir.string() + " -o " + cal.string(), rc);
  EXPECT_EQ(rc, 3) << out;
  EXPECT_NE(out.find("imu_status.csv:3: the IMU flagged 3 sample(s) gyro fault"), std::string::npos)
      << out;
  EXPECT_NE(out.find("error: 1 outlier IMU sample(s) (--force solves with them replaced by "
                     "their neighbours' mean); 1 run(s) of IMU samples flagged unfit (--force "
                     "solves with them used as recorded)"),
            std::string::npos)
      << out;
  EXPECT_FALSE(fs::exists(cal));
  out = rigcal("solve -q --force " + dir.string() + " -o " + cal.string(), rc);
  EXPECT_EQ(rc, 0) << out;
  const Calibration c = read_calibration(cal);
  EXPECT_TRUE(c.forced);
  EXPECT_NE(c.reason.find("1 run(s) of IMU samples flagged unfit, used as recorded"),
            std::string::npos)
      << c.reason;
  const auto j = nlohmann::json::parse(test::read_text(cal));
  ASSERT_EQ(j["unfit_imu_samples"].size(), 1u) << j;

  // Without imu_status.csv (an older recorder): nothing is known, nothing refused.
  fs::remove(dir / "imu_status.csv");
  EXPECT_TRUE(find_unfit_imu_samples(read_run(dir)).empty());
}

TEST(RigcalSolve, NotConvergedExitsThree) {
  const fs::path dir = write_run(noisy_paper_run(), "solve-iter");
  int rc = -1;
  const std::string out =
      rigcal("solve -q --iterations 1 " + dir.string() + " -o " + (dir / "c.json").string(), rc);
  EXPECT_EQ(rc, 3) << out;
  EXPECT_NE(out.find("not converged after 1 iteration"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir / "c.json"));
}

TEST(RigcalSolve, NoiseModelFactorAboveThresholdExitsThree) {
  // GIVEN a run whose dwells carry accelerometer offsets (constant in each
  //       dwell, 2,000 ug changing from step to step: a disturbed rig): no
  //       outlier sample, no extra scatter within a dwell, but Y2 scatter the
  //       white-noise model cannot explain
  rig::Run run = noisy_paper_run();
  std::mt19937_64 rng(7);
  std::normal_distribution<double> nd(0.0, 1.0);
  for (const StepWindow& w : run.steps) {
    const Vec3 offset_mps2 = 2000 * kMicroG * Vec3(nd(rng), nd(rng), nd(rng));
    for (auto& s : run.imu)
      if (s.t_s > w.rotate_end_s && s.t_s <= w.dwell_end_s) s.dv_b += offset_mps2 * 0.02;
  }
  ASSERT_TRUE(find_imu_outliers(run).empty());
  const SystematicResult r = solve_systematic(run);
  EXPECT_GT(r.noise_model_factor, kMaxNoiseModelFactor);
  const fs::path dir = write_run(run, "solve-factor");
  int rc = -1;
  const std::string out =
      rigcal("solve -q " + dir.string() + " -o " + (dir / "c.json").string(), rc);
  EXPECT_EQ(rc, 3) << out;
  EXPECT_NE(out.find("noise-model factor"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir / "c.json"));
}

TEST(RigcalSolve, NonPhysicalSiteAndBadTruthFileExitTwo) {
  const fs::path dir = write_run(noisy_paper_run(), "solve-site");
  fs::copy_file(dir / "run.json", dir / "run.json.good");
  std::string j = test::read_text(dir / "run.json");
  const auto g = j.find("\"gravity_mps2\"");
  j.replace(g, j.find(',', g) - g, "\"gravity_mps2\": 1e300");
  test::write_text(dir / "run.json", j);
  int rc = -1;
  std::string out = rigcal("solve -q " + dir.string(), rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("site.gravity_mps2 = 1e+300"), std::string::npos) << out;
  fs::rename(dir / "run.json.good", dir / "run.json");
  test::write_text(dir / "truth.json", R"({"format":"rig-calibration/1","method":5})");
  out = rigcal("solve -q " + dir.string() + " --truth " + (dir / "truth.json").string(), rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("\"method\" must be a string"), std::string::npos) << out;
}
