// The extended error model in the files and the slope method (issue 14):
// calibration.json with terms, extended values and covariance (old files
// still read), the slope method with `--terms core+Ka2`, its refusal of the
// terms it cannot observe, and `rigcal solve --terms/--fix` exit codes.
#include <gtest/gtest.h>

#include "emulated_runs.h"
#include "rig/calib/navigator.h"
#include "rig/calib/report.h"
#include "rig/calib/systematic_solver.h"
#include "rig/proto/run_format.h"
#include "rig/sim/record.h"
#include "rig/sim/scenario.h"
#include "synthetic_run.h"
#include "test_util.h"

using namespace rig;
namespace fs = std::filesystem;

namespace {
using rig::test::emulate;
// The navgrade-extended magnitudes on short paper windows, without noise.
sim::Scenario noise_free_with(bool ka2, bool lever, bool tga) {
  sim::Scenario s = sim::paper_scenario();
  s.timing.align_s = 60;
  s.timing.dwell_s = 60;
  s.imu_rate_hz = 50;
  s.noise = sim::ImuNoise{};
  s.stop_error_sigma_rad = 0;
  if (ka2) {
    s.extended[Ka2x] = 20 * kMicroGPerG2;
    s.extended[Ka2y] = -15 * kMicroGPerG2;
    s.extended[Ka2z] = 25 * kMicroGPerG2;
  }
  if (lever) {
    s.extended.segment<3>(Lyx) = Vec3(0.012, -0.008, 0.015);
    s.extended.segment<3>(Lzx) = Vec3(-0.010, 0.020, 0.009);
  }
  if (tga) s.extended[tGA] = 0.5e-3;
  return s;
}
}  // namespace

TEST(CalibrationFile, ExtendedTermsCovarianceAndTermSetRoundTrip) {
  const fs::path dir = test::temp_dir("calext");
  Calibration c;
  c.method = "systematic";
  c.parameters = test::paper_errors();
  c.sigma.setConstant(1e-7);
  c.has_sigma = true;
  c.terms = TermSet::parse("core+Ka2");
  c.extended[Ka2y] = 1.5e-6;
  c.extended_sigma[Ka2y] = 2e-8;
  c.covariance_names = {"Bax", "Ka2x"};
  c.covariance.resize(2, 2);
  c.covariance << 4e-12, 1e-15, 1e-15, 9e-16;
  write_calibration(dir / "c.json", c);
  const std::string text = test::read_text(dir / "c.json");
  EXPECT_NE(text.find("\"terms\": \"core+Ka2\""), std::string::npos) << text;
  EXPECT_NE(text.find("\"Ka2z\""), std::string::npos);  // every term of the set
  EXPECT_EQ(text.find("\"Lyx\""), std::string::npos);   // none outside it
  const Calibration back = read_calibration(dir / "c.json");
  EXPECT_EQ(back.terms.str(), "core+Ka2");
  EXPECT_EQ(back.parameters.k, c.parameters.k);
  EXPECT_EQ(back.extended, c.extended);
  EXPECT_EQ(back.extended_sigma, c.extended_sigma);
  EXPECT_EQ(back.covariance_names, c.covariance_names);
  EXPECT_EQ(back.covariance, c.covariance);
  // The file with `from` replaced by `to`: read_calibration's error.
  auto error_with = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    t.replace(t.find(from), from.size(), to);
    test::write_text(dir / "c.json", t);
    return test::input_error_of([&] { read_calibration(dir / "c.json"); });
  };
  // A term of the set missing from parameters, an unknown term set token
  // and a bad covariance name are named.
  EXPECT_NE(error_with("\"Ka2z\"", "\"Ka2q\"").find("Ka2z"), std::string::npos);
  EXPECT_NE(error_with("core+Ka2", "core+Ka9").find("c.json: terms: unknown term 'Ka9'"),
            std::string::npos);
  EXPECT_NE(
      error_with("\"Ka2x\"\n", "\"Ka2w\"\n").find("covariance.names: \"Ka2w\" is not a term name"),
      std::string::npos);
}

TEST(CalibrationFile, OldCoreFileStillReadsAsCore) {
  const fs::path dir = test::temp_dir("calold");
  std::string text = R"({"format": "rig-calibration/1", "method": "systematic", "parameters": {)";
  for (int i = 0; i < kNumParams; ++i)
    text += std::string(i ? "," : "") + "\"" + std::string(kParamNames[i]) + "\": 1e-6";
  text += "}}";
  test::write_text(dir / "c.json", text);
  const Calibration c = read_calibration(dir / "c.json");
  EXPECT_TRUE(c.terms.is_core());
  EXPECT_EQ(c.extended, TermVec::Zero());
  EXPECT_EQ(c.covariance.size(), 0);
  EXPECT_EQ(c.all_errors().k.head<kNumParams>(), ParamVec::Constant(1e-6));
}

TEST(CalibrationFile, TruthOfAnExtendedScenarioNamesItsTerms) {
  const sim::Scenario s = noise_free_with(true, false, true);
  const Calibration t = sim::truth_calibration(s);
  EXPECT_EQ(t.terms.str(), "core+Ka2+tGA");
  EXPECT_EQ(t.all_errors().k, s.true_errors().k);
}

// GIVEN a noise-free run with Ka2 present (no lever arms, no tGA)
// WHEN solved with core+Ka2 THEN every core term within the solver issue's
//      figures and Ka2 to 1e-3 of its value; with core alone the biases move
TEST(SlopeMethod, NoiseFreeRecoversKa2AndUnbiasedCore) {
  const sim::Scenario s = noise_free_with(true, false, false);
  const rig::Run run = emulate(s, 3);
  SolveOptions opt;
  opt.terms = TermSet::parse("core+Ka2");
  const SystematicResult r = solve_systematic(run, opt);
  ASSERT_TRUE(r.converged);
  EXPECT_EQ(r.estimated.size(), 24u);
  for (int i = 0; i < kNumParams; ++i)
    EXPECT_NEAR(r.estimate.k[i], s.errors.k[i], test::noise_free_tolerance(i)) << kParamNames[i];
  for (int i = Ka2x; i <= Ka2z; ++i)
    EXPECT_NEAR(r.estimate_all.k[i], s.extended[i], 1e-3 * std::abs(s.extended[i]))
        << kTermNames[i];
  const Calibration c = systematic_calibration(r, "systematic");
  EXPECT_EQ(c.covariance.rows(), 24);
  EXPECT_EQ(c.covariance_names[21], "Ka2x");
  EXPECT_NE(calibration_table(c).find("Ka2y   ug/g^2"), std::string::npos);
  // The core model absorbs Ka2 into the biases (the issue's 6-8 ug).
  const SystematicResult core = solve_systematic(run);
  double worst_bias = 0;
  for (int i = Bax; i <= Baz; ++i)
    worst_bias = std::max(worst_bias, std::abs(core.estimate.k[i] - s.errors.k[i]));
  EXPECT_GT(worst_bias, 1 * kMicroG);
}

// GIVEN lever arms and tGA present WHEN the set holds them unfixed THEN the
// slope method refuses, naming them; fixed at their truth it recovers the
// rest as on a run without them
TEST(SlopeMethod, RefusesLeverAndTgaUnlessFixed) {
  const sim::Scenario s = noise_free_with(true, true, true);
  const rig::Run run = emulate(s, 4);
  SolveOptions opt;
  opt.terms = TermSet::parse("core+Ka2+lever+tGA");
  const std::string e = test::input_error_of([&] { solve_systematic(run, opt); });
  EXPECT_NE(e.find("cannot observe Lyx, Lyy, Lyz, Lzx, Lzy, Lzz, tGA"), std::string::npos) << e;
  EXPECT_NE(e.find("--fix NAME=VALUE"), std::string::npos) << e;
  for (int i = Lyx; i <= tGA; ++i) opt.fixed.push_back(FixedTerm{i, s.extended[i]});
  const SystematicResult r = solve_systematic(run, opt);
  ASSERT_TRUE(r.converged);
  EXPECT_EQ(r.estimated.size(), 24u);
  for (int i = 0; i < kNumParams; ++i)
    EXPECT_NEAR(r.estimate.k[i], s.errors.k[i], test::noise_free_tolerance(i)) << kParamNames[i];
  for (int i = Ka2x; i <= Ka2z; ++i)
    EXPECT_NEAR(r.estimate_all.k[i], s.extended[i], 1e-3 * std::abs(s.extended[i]))
        << kTermNames[i];
  EXPECT_EQ(r.estimate_all.k[tGA], s.extended[tGA]);
}

// GIVEN a noise-free run with the paper's core errors (gyro misalignments of
//       5 arcmin) and the navgrade-extended lever arms, moved at 10 deg/s
//       (position moves at 20 deg/s per axis, 28 deg/s in all), and the
//       same run without any error
// WHEN the first is compensated with its true errors and both are navigated
// THEN the velocities agree to 2e-5 m/s all along: the lever arms'
//      centripetal term is taken with the gyro-compensated rate (with the
//      raw rate, 0.3 % of it stayed in: 1.6e-4 m/s); what remains is the
//      one-sample doublet at each start and end of an acceleration
//      (~4e-6 m/s; the change of rate is taken from the neighbours)
TEST(CompensateSamples, LeverArmsTakeTheGyroCompensatedRate) {
  auto scenario = [](bool errors) {
    sim::Scenario s = noise_free_with(false, errors, false);
    if (!errors) s.errors = ImuErrors{};
    rig::test::turn_fast(s);
    return s;
  };
  const sim::Scenario with = scenario(true);
  const rig::Run measured = emulate(with, 1), ideal = emulate(scenario(false), 1);
  ASSERT_EQ(measured.imu.size(), ideal.imu.size());
  std::vector<ImuSample> comp = measured.imu;
  compensate_samples(with.true_errors(), first_prev_t(measured), comp);
  NavigatorConfig cfg;
  cfg.site = measured.info.site;
  // The largest velocity difference of the navigated streams.
  auto worst_velocity_mps = [&](const std::vector<ImuSample>& x) {
    Navigator a(cfg), b(cfg);
    a.start(Mat3::Identity());
    b.start(Mat3::Identity());
    double prev = first_prev_t(measured), worst = 0;
    for (size_t k = 0; k < x.size(); ++k) {
      const double dt = x[k].t_s - prev;
      prev = x[k].t_s;
      a.update(x[k].dtheta_b, x[k].dv_b, dt);
      b.update(ideal.imu[k].dtheta_b, ideal.imu[k].dv_b, dt);
      worst = std::max(worst, (a.v_n() - b.v_n()).cwiseAbs().maxCoeff());
    }
    return worst;
  };
  EXPECT_LT(worst_velocity_mps(comp), 2e-5);
  // AND the lever arms were there to remove: the core alone leaves 50x more
  std::vector<ImuSample> core_only = measured.imu;
  compensate_samples(ExtendedErrors(with.errors), first_prev_t(measured), core_only);
  EXPECT_GT(worst_velocity_mps(core_only), 1e-3);
}

// The slope sensitivities of the extended columns against numeric ones:
// dY2 from re-observing the run compensated for a small step of a term.
TEST(SlopeMethod, ExtendedPhiColumnsMatchNumericDerivatives) {
  const sim::Scenario s = noise_free_with(false, false, false);
  const rig::Run run = emulate(s, 5);
  StepOptions so;
  so.extended = true;
  const auto base = observe_steps(run, Compensator(s.errors), so);
  // The core columns dKax and Bgx check the numeric method itself.
  for (int j : {int(dKax), int(Bgx), int(Ka2x), int(Ka2z), int(Ggxy), int(Ggzz)}) {
    const double h = j == dKax  ? 50 * kPpm
                     : j == Bgx ? 0.05 * kDegPerHour
                     : j < Ggxx ? 50 * kMicroGPerG2
                                : 0.5 * kDegPerHourPerG;
    // Central difference of Y2 in the estimate: the run compensated with
    // the truth except term j at +-h.
    Eigen::VectorXd yp(3 * base.size()), ym(3 * base.size());
    for (int sgn : {-1, 1}) {
      ExtendedErrors e(s.errors);
      e.k[j] += sgn * h;
      rig::Run r2 = run;
      compensate_samples(e, first_prev_t(run), r2.imu);
      StepOptions fo;
      fo.sensitivities = false;
      const auto st = observe_steps(r2, Compensator(), fo);
      for (size_t k = 0; k < st.size(); ++k) (sgn > 0 ? yp : ym).segment<3>(3 * k) = st[k].fit.Y2();
    }
    // Y2 = Phi (k_true - k_est): dY2/dk_est = -Phi.
    const Eigen::VectorXd dnum = -(yp - ym) / (2 * h);
    double worst = 0, scale = 0;
    for (size_t k = 0; k < base.size(); ++k)
      for (int a = 0; a < 3; ++a) {
        const double an = j < kNumParams ? base[k].Phi(a, j) : base[k].Phi_ext(a, j - kNumParams);
        worst = std::max(worst, std::abs(an - dnum[3 * k + a]));
        scale = std::max(scale, std::abs(dnum[3 * k + a]));
      }
    // The linear model's accuracy (block_s averaging, first order): the
    // core columns agree to the same 0.1-0.3 %.
    EXPECT_GT(scale, 0) << kTermNames[j];
    EXPECT_LT(worst, 5e-3 * scale) << kTermNames[j];
  }
}

TEST(Rigcal, SolveTermsAndFixBadInputExitWithCode2) {
  const sim::Scenario s = noise_free_with(true, true, true);
  const fs::path dir = test::temp_dir("rigcal-terms");
  {
    sim::FileRunSink sink(dir);
    sim::Scenario q = s;
    q.timing.align_s = q.timing.dwell_s = 10;
    sim::simulate(q, 1, sink);
  }
  const std::string solve = std::string(RIG_BIN_DIR) + "/rigcal solve -q " + dir.string();
  auto r = test::run_command(solve + " --terms core+Ka3");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--terms: unknown term 'Ka3'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("valid tokens: core, Ka2, lever, tGA, gsens, all"), std::string::npos);
  r = test::run_command(solve + " --terms core+lever");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("cannot observe Lyx"), std::string::npos) << r.output;
  r = test::run_command(solve + " --fix Lqq=1");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--fix: unknown term 'Lqq'"), std::string::npos) << r.output;
  r = test::run_command(solve + " --fix tGA=abc");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("not a finite number"), std::string::npos) << r.output;
  r = test::run_command(solve + " --method separated --terms core+Ka2");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("21 core terms only"), std::string::npos) << r.output;
  fs::remove_all(dir);
}
