// The Kalman estimator (calib/README.md "Kalman estimator"): its block
// model against numerical derivatives of the navigator, recovery on
// noise-free runs, errors against its sigma, divergence and observability
// refusals, and the Cramer-Rao bound against the slope method's sigma.
#include <gtest/gtest.h>

#include <array>
#include <filesystem>
#include <random>

#include "emulated_runs.h"
#include "rig/calib/cramer_rao.h"
#include "rig/calib/kalman_solver.h"
#include "rig/calib/navigator.h"
#include "rig/calib/systematic_solver.h"
#include "rig/studies/cramer_rao_scenario.h"

using namespace rig;

namespace {

using rig::test::emulate;
using rig::test::short_paper;
namespace fs = std::filesystem;

/// The short paper plan without noise or stop errors, with the
/// navgrade-extended Ka2 and (gsens) a g-sensitivity of a few deg/h/g on
/// every gyro axis (a MEMS-class term, far above the core gyro biases).
sim::Scenario noise_free_extended(bool gsens) {
  sim::Scenario s = short_paper();
  s.noise = sim::ImuNoise{};
  s.stop_error_sigma_rad = 0;
  s.extended[Ka2x] = 20 * kMicroGPerG2;
  s.extended[Ka2y] = -15 * kMicroGPerG2;
  s.extended[Ka2z] = 25 * kMicroGPerG2;
  if (gsens) {
    const double g[9] = {3.0, -1.5, 0.8, 1.2, -4.0, 2.0, -0.6, 2.5, 5.0};
    for (int j = 0; j < 9; ++j) s.extended[Ggxx + j] = g[j] * kDegPerHourPerG;
  }
  return s;
}

/// Every estimated term of `r` within 4.5 of its sigma of `truth`.
void expect_within_sigma(const KalmanResult& r, const TermVec& truth, uint64_t seed) {
  ASSERT_TRUE(r.converged) << "seed " << seed;
  for (int i : r.estimated)
    EXPECT_LT(std::abs(r.estimate_all.k[i] - truth[i]), 4.5 * r.sigma_all[i])
        << "seed " << seed << " " << kTermNames[i];
}

/// Every estimated term of `r` against the truth of `s`: the core within
/// the solver issue's noise-free figures, the others to 1e-3 of their value.
void expect_noise_free_recovery(const KalmanResult& r, const sim::Scenario& s) {
  const TermVec truth = s.true_errors().k;
  for (int i : r.estimated) {
    const double tol =
        i < kNumParams ? rig::test::noise_free_tolerance(i) : 1e-3 * std::abs(truth[i]);
    EXPECT_NEAR(r.estimate_all.k[i], truth[i], tol) << kTermNames[i];
  }
}

// Navigates one block of exact increments of a turn about `axis_b` at
// `rate` from C0 with errors `k` in the sensor, from attitude error phi0
// and velocity error v0; returns [phi; dv] at the end against the
// error-free navigation.
struct BlockCase {
  Mat3 C0;
  Vec3 axis_b;
  double rate_radps;
  Site site;
  double rate_hz = 200, d_s = 0.1;
};

/// The sensor's output over [t0, t0 + dt] for the turn of `c` (error-free
/// parts, midpoint rule on 16 sub-steps): dtheta and dv at the table
/// centre over the gyro interval, and over the accelerometer interval
/// (lagging by tGA) the force at each accelerometer and its square.
struct BlockIncrements {
  Vec3 th = Vec3::Zero(), dv = Vec3::Zero(), f2 = Vec3::Zero();
  Mat3 dv_at_accel = Mat3::Zero();
};
BlockIncrements block_increments(const BlockCase& c, const ExtendedErrors& err, double t0,
                                 double dt) {
  const Vec3 g_up(0, 0, c.site.gravity_mps2);
  auto C_at = [&](double t) {
    return Mat3(c.C0 * Eigen::AngleAxisd(c.rate_radps * t, c.axis_b).toRotationMatrix());
  };
  BlockIncrements b;
  for (int j = 0; j < 16; ++j) {
    const double t = t0 + (j + 0.5) / 16.0 * dt;
    const Mat3 C = C_at(t);
    b.th += dt / 16 * (c.rate_radps * c.axis_b + C.transpose() * c.site.w_ie_n());
    b.dv += dt / 16 * (C.transpose() * g_up);
    const double ta = t - err.tGA_s();
    const Mat3 Ca = C_at(ta);
    const Vec3 w = c.rate_radps * c.axis_b + Ca.transpose() * c.site.w_ie_n();
    // The rate is constant in the body but for the Earth rate's share: the
    // angular acceleration is ~1e-5 rad/s^2, its lever effect negligible.
    for (int i = 0; i < 3; ++i) {
      const Vec3 f =
          specific_force_at(Ca.transpose() * g_up, w, Vec3::Zero(), err.accel_position_b(i));
      b.dv_at_accel.col(i) += dt / 16 * f;
      b.f2[i] += dt / 16 * f[i] * f[i];
    }
  }
  return b;
}

// Navigates one block of exact increments of a turn about `axis_b` at
// `rate` from C0 with errors `err` in the sensor (every term of the
// extended model), from attitude error phi0 and velocity error v0; returns
// [phi; dv] at the end against the error-free navigation.
Eigen::Matrix<double, 6, 1> navigate_block(const BlockCase& c, const Vec3& phi0, const Vec3& v0,
                                           const ExtendedErrors& err) {
  const int n = static_cast<int>(std::lround(c.d_s * c.rate_hz));
  const double dt = 1.0 / c.rate_hz;
  const ExtendedErrorApplier apply(err);
  NavigatorConfig cfg;
  cfg.site = c.site;
  Navigator truth(cfg), nav(cfg);
  truth.start(c.C0);
  nav.start((Mat3::Identity() - skew(phi0)) * c.C0, v0);
  for (int k = 0; k < n; ++k) {
    // Both navigations see the same increments, only the errors differ.
    const BlockIncrements b = block_increments(c, err, k * dt, dt);
    truth.update(b.th, b.dv, dt);
    nav.update(apply.dtheta(b.th, b.dv, dt), apply.dv(b.dv_at_accel, b.f2, dt), dt);
  }
  // C_computed = (I - [phi x]) C_true.
  const Mat3 E = Mat3::Identity() - nav.C_bn() * truth.C_bn().transpose();
  const Vec3 phi(0.5 * (E(2, 1) - E(1, 2)), 0.5 * (E(0, 2) - E(2, 0)), 0.5 * (E(1, 0) - E(0, 1)));
  Eigen::Matrix<double, 6, 1> x;
  x << phi, nav.v_n() - truth.v_n();
  return x;
}

/// A random block (attitude, axis, latitude) with the trial's rate (0, 5,
/// 12, 20 deg/s: up to a 2-deg turn in the block, the filter's largest) and
/// the block model from its means, fdot from the force at its ends.
struct RandomBlock {
  BlockCase c;
  KalmanBlockModel m;
};
RandomBlock random_block(std::mt19937& rng, int trial) {
  std::uniform_real_distribution<double> u(-1, 1);
  RandomBlock r;
  BlockCase& c = r.c;
  c.C0 =
      Eigen::AngleAxisd(3 * u(rng), Vec3(u(rng), u(rng), u(rng)).normalized()).toRotationMatrix();
  c.axis_b = Vec3(u(rng), u(rng), u(rng)).normalized();
  c.rate_radps = std::array{0.0, 5.0, 12.0, 20.0}[trial] * kDeg;
  c.site.latitude_rad = 60 * kDeg * u(rng);
  // The model's inputs: block means and the mid-block attitude.
  const int n = static_cast<int>(std::lround(c.d_s * c.rate_hz));
  const Vec3 w_b = c.rate_radps * c.axis_b;  // + Earth rate (below)
  const Vec3 g_up(0, 0, c.site.gravity_mps2);
  Vec3 w_mean = Vec3::Zero(), f_mean = Vec3::Zero();
  for (int j = 0; j < 64 * n; ++j) {
    const double t = (j + 0.5) / (64.0 * n) * c.d_s;
    const Mat3 C = c.C0 * Eigen::AngleAxisd(c.rate_radps * t, c.axis_b).toRotationMatrix();
    w_mean += (w_b + C.transpose() * c.site.w_ie_n()) / (64.0 * n);
    f_mean += C.transpose() * g_up / (64.0 * n);
  }
  const Mat3 C1 = c.C0 * Eigen::AngleAxisd(c.rate_radps * c.d_s, c.axis_b).toRotationMatrix();
  const Vec3 fdot = (C1.transpose() * g_up - c.C0.transpose() * g_up) / c.d_s;
  r.m = kalman_block_model(c.C0, C1, w_mean, f_mean, c.site.w_ie_n(), c.d_s, Vec3::Zero(), fdot);
  return r;
}

/// Central difference of navigate_block in term j with step h.
Eigen::Matrix<double, 6, 1> numerical_b_column(const BlockCase& c, int j, double h) {
  ExtendedErrors ep, em;
  ep.k[j] = h;
  em.k[j] = -h;
  return (navigate_block(c, Vec3::Zero(), Vec3::Zero(), ep) -
          navigate_block(c, Vec3::Zero(), Vec3::Zero(), em)) /
         (2 * h);
}

}  // namespace

// GIVEN random attitudes, turn axes, rates up to 20 deg/s and latitudes
// THEN every column of the block model's A (attitude, velocity) and B (the
//      21 terms) matches central differences of the navigator to 1e-3 of
//      its norm
TEST(Kalman, BlockModelMatchesNumericalDerivativeOfNavigator) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 4; ++trial) {
    const auto [c, m] = random_block(rng, trial);
    const double h_phi = 1e-6, h_v = 1e-4;
    for (int j = 0; j < 6; ++j) {
      Vec3 p = Vec3::Zero(), v = Vec3::Zero();
      const double h = j < 3 ? h_phi : h_v;
      (j < 3 ? p : v)[j % 3] = h;
      const Eigen::Matrix<double, 6, 1> col =
          (navigate_block(c, p, v, {}) - navigate_block(c, -p, -v, {})) / (2 * h);
      EXPECT_LT((col - m.A.col(j)).norm(), 1e-3 * m.A.col(j).norm())
          << "trial " << trial << " A column " << j << "\n"
          << col.transpose() << "\n"
          << m.A.col(j).transpose();
    }
    for (int j = 0; j < kNumParams; ++j) {
      const Eigen::Matrix<double, 6, 1> col = numerical_b_column(c, j, 1e-5);
      const double norm = m.B.col(j).norm();
      if (norm == 0) {
        EXPECT_LT(col.norm(), 1e-9) << "trial " << trial << " " << kParamNames[j];
        continue;
      }
      EXPECT_LT((col - m.B.col(j)).norm(), 1e-3 * norm)
          << "trial " << trial << " " << kParamNames[j] << "\n"
          << col.transpose() << "\n"
          << m.B.col(j).transpose();
    }
  }
}

// GIVEN the same random blocks and a sensor with each extended term
//       (Ka2, lever arms, tGA, g-sensitivity) in turn
// THEN the block model's B column of the term (term_jacobian at the block
//      means, fdot from the block's ends) matches central differences of
//      the navigator to 1e-3 of its norm (the lever arms' wdot part is not
//      exercised: the turns are at constant rate)
TEST(Kalman, ExtendedBlockColumnsMatchNumericalDerivativeOfNavigator) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 4; ++trial) {
    const auto [c, m] = random_block(rng, trial);
    for (int j = kNumParams; j < kNumTerms; ++j) {
      const TermGroup g = term_group(j);
      const double h = g == TermGroup::Ka2     ? 1e-5
                       : g == TermGroup::lever ? 1e-2
                       : g == TermGroup::tGA   ? 1e-4
                                               : 1e-5;
      const Eigen::Matrix<double, 6, 1> col = numerical_b_column(c, j, h);
      const double norm = m.B.col(j).norm();
      EXPECT_LT((col - m.B.col(j)).norm(), std::max(1e-3 * norm, 1e-9))
          << "trial " << trial << " " << kTermNames[j] << "\n"
          << col.transpose() << "\n"
          << m.B.col(j).transpose();
      // Every extended term acts in a turn; Ka2 and gsens in a dwell too.
      if (trial > 0 || g == TermGroup::Ka2 || g == TermGroup::gsens) {
        EXPECT_GT(norm, 1e-8) << "trial " << trial << " " << kTermNames[j];
      }
    }
  }
}

// GIVEN the paper scenario without noise and without table stop error
// THEN the Kalman estimator recovers every term within 0.02 ppm, 0.1 ug,
//      0.02 arcsec, 0.0002 deg/h, from zero, in a few passes
TEST(Kalman, NoiseFreePaperScenarioWithinTolerance) {
  sim::Scenario s = short_paper();
  s.noise = sim::ImuNoise{};
  s.stop_error_sigma_rad = 0;
  const KalmanResult r = solve_kalman(emulate(s, 1));
  ASSERT_TRUE(r.converged);
  EXPECT_EQ(r.observability.rank, kNumParams);
  for (int i = 0; i < kNumParams; ++i)
    EXPECT_NEAR(r.estimate.k[i], s.errors.k[i], rig::test::noise_free_tolerance(i))
        << kParamNames[i];
}

// GIVEN the paper's noise and stop errors, another latitude and azimuth
// THEN every error is within 3.5 predicted sigmas and the innovations are
//      consistent with the noise model (factor within 10 %)
TEST(Kalman, NoisyRunErrorsWithinPredictedSigma) {
  sim::Scenario s = short_paper();
  s.site.latitude_rad = -20 * kDeg;
  s.base_azimuth_rad = 30 * kDeg;
  for (uint64_t seed : {11u, 12u}) {
    const KalmanResult r = solve_kalman(emulate(s, seed));
    ASSERT_TRUE(r.converged);
    EXPECT_NEAR(r.noise_model_factor, 1.0, 0.1);
    for (int i = 0; i < kNumParams; ++i)
      EXPECT_LT(std::abs(r.estimate.k[i] - s.errors.k[i]), 3.5 * r.sigma[i])
          << "seed " << seed << " " << kParamNames[i];
  }
}

// GIVEN a run where the IMU slides on the table during step 5's dwell
//       (0.5 mg for 10 s)
// THEN the filter's innovation test refuses it naming step 5
TEST(Kalman, DivergenceNamesTheStep) {
  sim::Scenario s = short_paper();
  rig::Run run = emulate(s, 3);
  const StepWindow& w = run.steps[4];
  for (auto& smp : run.imu)
    if (smp.t_s > w.rotate_end_s + 10 && smp.t_s < w.rotate_end_s + 20)
      smp.dv_b += Vec3(5e-3, 0, 0) / s.imu_rate_hz;  // 5 mm/s^2 for 10 s
  try {
    solve_kalman(run);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("step " + std::to_string(w.step) + ":"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("diverged"), std::string::npos) << e.what();
  }
}

// GIVEN a run cut to its first two steps (turns about one axis only)
// THEN it is refused naming terms in the null space
TEST(Kalman, UnobservableTermsAreNamed) {
  rig::Run run = emulate(short_paper(), 4);
  run.steps.resize(2);
  try {
    solve_kalman(run);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unobservable"), std::string::npos) << e.what();
  }
}

// GIVEN the short paper plan's noise-free trajectory and the paper's noise
// THEN the Cramer-Rao bound is at or below the slope method's predicted
//      sigma for every term (the slope method uses part of the samples),
//      and the Kalman filter's sigma on a noisy run of the plan is within
//      10 % of the bound
TEST(Kalman, CramerRaoBoundBelowSlopeMethodAndMatchesFilterSigma) {
  sim::Scenario s = short_paper();
  const NoiseDensities q =
      one_second_average_densities(s.noise.accel_sigma_1s_mps2, s.noise.gyro_sigma_1s_radps);
  const CramerRaoBound b = studies::scenario_cramer_rao_bound(s);
  const rig::Run noisy = emulate(s, 21);
  const SystematicResult slope = solve_systematic(noisy);
  KalmanSolveOptions ko;
  ko.q = q;
  const KalmanResult kal = solve_kalman(noisy, ko);
  for (int i = 0; i < kNumParams; ++i) {
    EXPECT_LT(b.sigma[i], 1.02 * slope.sigma[i]) << kParamNames[i];
    EXPECT_NEAR(kal.sigma[i] / b.sigma[i], 1.0, 0.1) << kParamNames[i];
  }
}

// GIVEN the independent generator's noise-free run (50 Hz, 5 deg/s moves)
// THEN the Kalman estimator converges, its innovation test passes on the
//      converged pass, and every term is recovered to 1e-6 of its value
//      (before: the second pass, still far from the truth, tripped the
//      test at step 5 and the run was refused)
TEST(ForeignRuns, KalmanIdealRunRecoversEveryTerm) {
  const rig::Run run = rig::read_run(test::foreign_dir() / "run-ideal");
  const Calibration truth = read_calibration(test::foreign_dir() / "run-ideal.truth.json");
  const KalmanResult r = solve_kalman(run);
  ASSERT_TRUE(r.converged);
  EXPECT_EQ(r.observability.rank, kNumParams);
  for (int i = 0; i < kNumParams; ++i)
    EXPECT_LT(std::abs(r.estimate.k[i] - truth.parameters.k[i]),
              1e-6 * std::abs(truth.parameters.k[i]) + 1e-6 * param_unit_si(i))
        << kParamNames[i];
}

// The Kalman estimator on the noisy file: within 3.5 of its sigma.
TEST(ForeignRuns, KalmanNoisyRunWithinThreeAndAHalfSigma) {
  const rig::Run run = rig::read_run(test::foreign_dir() / "run-noisy");
  const Calibration truth = read_calibration(test::foreign_dir() / "run-noisy.truth.json");
  const KalmanResult r = solve_kalman(run);
  ASSERT_TRUE(r.converged);
  EXPECT_EQ(r.observability.rank, kNumParams);
  for (int i = 0; i < kNumParams; ++i)
    EXPECT_LT(std::abs(r.estimate.k[i] - truth.parameters.k[i]), 3.5 * r.sigma[i])
        << kParamNames[i];
}

// GIVEN a noise-free run with the navgrade-extended Ka2 (issue 14)
// WHEN solved by the Kalman method with core+Ka2
// THEN every core term within the noise-free figures and Ka2 to 1e-3 of
//      its value; the calibration record names the set and its covariance;
//      the core alone is refused by the innovation test
TEST(Kalman, NoiseFreeRecoversKa2) {
  const sim::Scenario s = noise_free_extended(false);
  const rig::Run run = emulate(s, 1);
  KalmanSolveOptions opt;
  opt.terms = TermSet::parse("core+Ka2");
  const KalmanResult r = solve_kalman(run, opt);
  ASSERT_TRUE(r.converged);
  EXPECT_EQ(r.estimated.size(), 24u);
  EXPECT_EQ(r.observability.rank, 24);
  expect_noise_free_recovery(r, s);
  const Calibration c = kalman_calibration(r);
  EXPECT_EQ(c.method, "kalman");
  EXPECT_EQ(c.terms.str(), "core+Ka2");
  EXPECT_EQ(c.covariance.rows(), 24);
  EXPECT_EQ(c.covariance_names[23], "Ka2z");
  EXPECT_EQ(c.extended[Ka2y], r.estimate_all.k[Ka2y]);
  // The core alone cannot explain the run: its innovation test refuses it.
  const std::string e = rig::test::input_error_of([&] { solve_kalman(run); });
  EXPECT_NE(e.find("the error model lacks a term (try --terms)"), std::string::npos) << e;
}

// GIVEN a noise-free run with Ka2 and a g-sensitivity of up to 5 deg/h/g
// WHEN solved with core+Ka2+gsens
// THEN all 33 terms are recovered (core within the noise-free figures, the
//      others to 1e-3 of their value)
TEST(Kalman, NoiseFreeRecoversGSensitivity) {
  const sim::Scenario s = noise_free_extended(true);
  KalmanSolveOptions opt;
  opt.terms = TermSet::parse("core+Ka2+gsens");
  const KalmanResult r = solve_kalman(emulate(s, 2), opt);
  ASSERT_TRUE(r.converged);
  EXPECT_EQ(r.estimated.size(), 33u);
  EXPECT_EQ(r.observability.rank, 33);
  expect_noise_free_recovery(r, s);
}

// GIVEN the paper's noise and stop errors with the navgrade-extended Ka2
// WHEN solved with core+Ka2 (a few seeds)
// THEN every error of the 24 terms is within 4.5 predicted sigmas
TEST(Kalman, NoisyKa2RunErrorsWithinPredictedSigma) {
  sim::Scenario s = noise_free_extended(false);
  const sim::Scenario paper = short_paper();
  s.noise = paper.noise;
  s.stop_error_sigma_rad = paper.stop_error_sigma_rad;
  const TermVec truth = s.true_errors().k;
  KalmanSolveOptions opt;
  opt.terms = TermSet::parse("core+Ka2");
  for (uint64_t seed : {31u, 32u, 33u})
    expect_within_sigma(solve_kalman(emulate(s, seed), opt), truth, seed);
}

// GIVEN a noisy run with Ka2 and the prior of core+Ka2 (the first 24 terms)
// WHEN one pass runs with the 24 parameter states kalman_pass picks for it,
//      and one with all 40 (forced by a prior of 1e-150 on Ggzz, far too
//      small to move anything)
// THEN both give the same estimate and covariance of the 24 terms (to
//      rounding: 1e-6 of each sigma, 1e-8 of each variance)
TEST(Kalman, Ka2PassWith24StatesEqualsThe40StatePass) {
  sim::Scenario s = noise_free_extended(false);
  s.noise = short_paper().noise;
  const rig::Run run = emulate(s, 41);
  const NoiseDensities q = one_second_average_densities(10 * kMicroG, 0.01 * kDegPerHour);
  const TermVec prior24 = kalman_default_prior_sigma(TermSet::parse("core+Ka2"));
  TermVec prior40 = prior24;
  prior40[Ggzz] = 1e-150;
  const KalmanPass p24 = kalman_pass(run, Compensator{}, q, prior24);
  const KalmanPass p40 = kalman_pass(run, Compensator{}, q, prior40);
  EXPECT_EQ(p24.updates, p40.updates);
  for (int i = 0; i <= Ka2z; ++i) {
    const double sigma = std::sqrt(p24.P(i, i));
    ASSERT_GT(sigma, 0.0) << kTermNames[i];
    EXPECT_NEAR(p24.dk[i], p40.dk[i], 1e-6 * sigma) << kTermNames[i];
    EXPECT_NEAR(p24.P(i, i), p40.P(i, i), 1e-8 * p24.P(i, i)) << kTermNames[i];
  }
  for (int i = Ka2z + 1; i < kNumTerms; ++i) EXPECT_EQ(p24.dk[i], 0.0) << kTermNames[i];
}

// GIVEN the paper's noise with the navgrade-extended Ka2 at other sites,
//       rates, windows and IMU rates (equator, 85 deg N, 45 deg S; 1-15
//       deg/s; 30-120 s; 50-400 Hz)
// WHEN solved by both estimators with core+Ka2
// THEN every one of the 24 terms is within 4.5 sigma of its truth (a
//      40-case sweep of the same grid: worst 3.6 sigma)
TEST(Kalman, BothEstimatorsRecoverKa2AtOtherSitesRatesAndWindows) {
  struct Case {
    double lat_deg, rate_dps, window_s, imu_hz;
  };
  for (const Case& c : {Case{2, 15, 30, 400}, Case{85, 1, 30, 50}, Case{-45, 5, 120, 50}}) {
    sim::Scenario s = sim::paper_scenario();
    s.site.latitude_rad = c.lat_deg * kDeg;
    s.timing.rate_radps = c.rate_dps * kDeg;
    s.timing.accel_radps2 = std::max(c.rate_dps, 5.0) * kDeg;
    for (auto& a : s.axes) {
      a.max_rate_radps = 20 * kDeg;
      a.max_accel_radps2 = 20 * kDeg;
    }
    s.timing.align_s = s.timing.dwell_s = c.window_s;
    s.imu_rate_hz = c.imu_hz;
    s.extended[Ka2x] = 20 * kMicroGPerG2;
    s.extended[Ka2y] = -15 * kMicroGPerG2;
    s.extended[Ka2z] = 25 * kMicroGPerG2;
    const TermVec truth = s.true_errors().k;
    const rig::Run run = emulate(s, 101);
    const std::string where = "latitude " + std::to_string(c.lat_deg) + " deg, " +
                              std::to_string(c.rate_dps) + " deg/s: ";
    SolveOptions so;
    so.terms = TermSet::parse("core+Ka2");
    const SystematicResult slope = solve_systematic(run, so);
    ASSERT_TRUE(slope.converged) << where;
    KalmanSolveOptions ko;
    ko.terms = so.terms;
    const KalmanResult kal = solve_kalman(run, ko);
    ASSERT_TRUE(kal.converged) << where;
    for (int i : so.terms.indices()) {
      EXPECT_LT(std::abs(slope.estimate_all.k[i] - truth[i]), 4.5 * slope.sigma_all[i])
          << where << "slope " << kTermNames[i];
      EXPECT_LT(std::abs(kal.estimate_all.k[i] - truth[i]), 4.5 * kal.sigma_all[i])
          << where << "kalman " << kTermNames[i];
    }
  }
}

/// The noise-free run with every extended term: the navgrade-extended Ka2,
/// lever arms and tGA and (gsens) the g-sensitivity above, on 20-s windows
/// at 200 Hz, rotations at 10 deg/s and 10 deg/s^2 (the lever arms and tGA
/// act only while turning).
sim::Scenario noise_free_lever_tga(bool gsens = false) {
  sim::Scenario s = noise_free_extended(gsens);
  rig::test::turn_fast(s);
  s.extended.segment<3>(Lyx) = Vec3(0.012, -0.008, 0.015);
  s.extended.segment<3>(Lzx) = Vec3(-0.010, 0.020, 0.009);
  s.extended[tGA] = 0.5e-3;
  return s;
}

// GIVEN a noise-free run with every extended term: Ka2, the inner lever
//       arms, tGA and the g-sensitivity
// WHEN solved by the Kalman method with all terms
// THEN all 40 are recovered (core within the noise-free figures, the
//      others to 1e-3 of their value) and the innovation test passes; the
//      core+Ka2+gsens set is refused there (the lever arms and tGA move the
//      velocity in every rotation)
TEST(Kalman, NoiseFreeRecoversEveryExtendedTerm) {
  const sim::Scenario s = noise_free_lever_tga(true);
  const rig::Run run = emulate(s, 5);
  KalmanSolveOptions opt;
  opt.terms = TermSet::parse("all");
  const KalmanResult r = solve_kalman(run, opt);
  ASSERT_TRUE(r.converged);
  EXPECT_EQ(r.estimated.size(), 40u);
  EXPECT_EQ(r.observability.rank, 40);
  expect_noise_free_recovery(r, s);
  opt.terms = TermSet::parse("core+Ka2+gsens");
  const std::string e = rig::test::input_error_of([&] { solve_kalman(run, opt); });
  EXPECT_NE(e.find("the error model lacks a term (try --terms)"), std::string::npos) << e;
}

// GIVEN sim/scenarios/navgrade-extended.toml (paper noise, Ka2, lever arms,
//       tGA, 10 deg/s rotations) on 60-s windows
// WHEN solved with core+Ka2+lever+tGA (a few seeds)
// THEN every error of the 31 terms is within 4.5 predicted sigmas
TEST(Kalman, NoisyNavgradeExtendedErrorsWithinPredictedSigma) {
  sim::Scenario s = sim::read_scenario_file(RIG_SOURCE_DIR "/sim/scenarios/navgrade-extended.toml");
  s.timing.align_s = s.timing.dwell_s = 60;
  const TermVec truth = s.true_errors().k;
  KalmanSolveOptions opt;
  opt.terms = TermSet::parse("core+Ka2+lever+tGA");
  for (uint64_t seed : {41u, 42u, 43u})
    expect_within_sigma(solve_kalman(emulate(s, seed), opt), truth, seed);
}

// GIVEN navgrade-extended as it is (300-s windows), seeds 8 and 48: the two
//       runs of the 100-run Monte-Carlo on which all 40 terms failed from
//       zero (48 refused with a false null space after pass 2, 8 not
//       converged in 8 passes) while the first pass ran at the data's own
//       noise densities
// WHEN the Kalman method estimates every term from zero
// THEN it converges within 5 passes, rank 40, every term within 4.5 sigma
TEST(Kalman, AllFortyTermsConvergeFromZeroOnTheRunsThatOnceFailed) {
  const sim::Scenario s =
      sim::read_scenario_file(RIG_SOURCE_DIR "/sim/scenarios/navgrade-extended.toml");
  const TermVec truth = s.true_errors().k;
  KalmanSolveOptions opt;
  opt.terms = TermSet::all();
  for (uint64_t seed : {8u, 48u}) {
    const KalmanResult r = solve_kalman(emulate(s, seed), opt);
    EXPECT_TRUE(r.converged) << "seed " << seed;
    EXPECT_LE(r.iterations, 5) << "seed " << seed;
    EXPECT_EQ(r.observability.rank, kNumTerms) << "seed " << seed;
    expect_within_sigma(r, truth, seed);
  }
}

// GIVEN a recorded noise-free run with lever arms and tGA
// THEN `rigcal solve --method kalman --terms core+Ka2+lever+tGA` writes
//      calibration.json with the set, its terms and their covariance, and
//      with --fix the pinned term at its value; an unknown token exits 2
//      naming it
TEST(Kalman, RigcalWritesLeverArmsAndTga) {
  const sim::Scenario s = noise_free_lever_tga();
  const fs::path dir = rig::test::temp_dir("kalman-terms");
  {
    sim::FileRunSink sink(dir);
    sim::simulate(s, 6, sink);
  }
  const std::string solve =
      std::string(RIG_BIN_DIR) + "/rigcal solve -q --method kalman " + dir.string();
  auto r = rig::test::run_command(solve + " --terms core+lever+tGAx");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("unknown term 'tGAx'"), std::string::npos) << r.output;
  const fs::path out = dir / "calibration.json";
  r = rig::test::run_command(solve + " --terms core+Ka2+lever+tGA -o " + out.string());
  EXPECT_EQ(r.exit_code, 0) << r.output;
  const Calibration c = read_calibration(out);
  EXPECT_EQ(c.method, "kalman");
  EXPECT_EQ(c.terms.str(), "core+Ka2+lever+tGA");
  EXPECT_EQ(c.covariance.rows(), 31);
  for (int i = Ka2x; i <= tGA; ++i)
    EXPECT_NEAR(c.extended[i], s.extended[i], 1e-3 * std::abs(s.extended[i])) << kTermNames[i];
  // AND --fix pins a term: written at its value with sigma 0, out of the
  // covariance, the others still recovered
  r = rig::test::run_command(solve + " --terms core+Ka2+lever+tGA --fix tGA=0.0005 -o " +
                             out.string());
  EXPECT_EQ(r.exit_code, 0) << r.output;
  const Calibration f = read_calibration(out);
  EXPECT_EQ(f.extended[tGA], 0.0005);
  EXPECT_EQ(f.extended_sigma[tGA], 0.0);
  EXPECT_EQ(f.covariance.rows(), 30);
  for (int i = Lyx; i <= Lzz; ++i)
    EXPECT_NEAR(f.extended[i], s.extended[i], 1e-3 * std::abs(s.extended[i])) << kTermNames[i];
  fs::remove_all(dir);
}
