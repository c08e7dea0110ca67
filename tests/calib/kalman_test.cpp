// The Kalman estimator (calib/README.md "Kalman estimator"): its block
// model against numerical derivatives of the navigator, recovery on
// noise-free runs, errors against its sigma, divergence and observability
// refusals, and the Cramer-Rao bound against the slope method's sigma.
#include <gtest/gtest.h>

#include <array>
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

Eigen::Matrix<double, 6, 1> navigate_block(const BlockCase& c, const Vec3& phi0, const Vec3& v0,
                                           const ImuErrors& err) {
  const int n = static_cast<int>(std::lround(c.d_s * c.rate_hz));
  const double dt = 1.0 / c.rate_hz;
  const ErrorApplier apply(err);
  NavigatorConfig cfg;
  cfg.site = c.site;
  Navigator truth(cfg), nav(cfg);
  truth.start(c.C0);
  nav.start((Mat3::Identity() - skew(phi0)) * c.C0, v0);
  const Vec3 g_up(0, 0, c.site.gravity_mps2);
  for (int k = 0; k < n; ++k) {
    // Midpoint-rule increments on 16 sub-steps (exact enough: both
    // navigations see the same increments, only the errors differ).
    Vec3 th = Vec3::Zero(), dv = Vec3::Zero();
    for (int j = 0; j < 16; ++j) {
      const double t = (k + (j + 0.5) / 16.0) * dt;
      const Mat3 C = c.C0 * Eigen::AngleAxisd(c.rate_radps * t, c.axis_b).toRotationMatrix();
      th += dt / 16 * (c.rate_radps * c.axis_b + C.transpose() * c.site.w_ie_n());
      dv += dt / 16 * (C.transpose() * g_up);
    }
    truth.update(th, dv, dt);
    nav.update(apply.dtheta(th, dt), apply.dv(dv, dt), dt);
  }
  // C_computed = (I - [phi x]) C_true.
  const Mat3 E = Mat3::Identity() - nav.C_bn() * truth.C_bn().transpose();
  const Vec3 phi(0.5 * (E(2, 1) - E(1, 2)), 0.5 * (E(0, 2) - E(2, 0)), 0.5 * (E(1, 0) - E(0, 1)));
  Eigen::Matrix<double, 6, 1> x;
  x << phi, nav.v_n() - truth.v_n();
  return x;
}

}  // namespace

// GIVEN random attitudes, turn axes, rates up to 20 deg/s and latitudes
// THEN every column of the block model's A (attitude, velocity) and B (the
//      21 terms) matches central differences of the navigator to 1e-3 of
//      its norm
TEST(Kalman, BlockModelMatchesNumericalDerivativeOfNavigator) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 4; ++trial) {
    BlockCase c;
    c.C0 =
        Eigen::AngleAxisd(3 * u(rng), Vec3(u(rng), u(rng), u(rng)).normalized()).toRotationMatrix();
    c.axis_b = Vec3(u(rng), u(rng), u(rng)).normalized();
    // Up to 20 deg/s: a 2-deg turn in the block, the filter's largest.
    c.rate_radps = std::array{0.0, 5.0, 12.0, 20.0}[trial] * kDeg;
    c.site.latitude_rad = 60 * kDeg * u(rng);
    // The model's inputs: block means and the mid-block attitude.
    const int n = static_cast<int>(std::lround(c.d_s * c.rate_hz));
    const Vec3 w_b = c.rate_radps * c.axis_b;  // + Earth rate (below)
    Vec3 w_mean = Vec3::Zero(), f_mean = Vec3::Zero();
    for (int j = 0; j < 64 * n; ++j) {
      const double t = (j + 0.5) / (64.0 * n) * c.d_s;
      const Mat3 C = c.C0 * Eigen::AngleAxisd(c.rate_radps * t, c.axis_b).toRotationMatrix();
      w_mean += (w_b + C.transpose() * c.site.w_ie_n()) / (64.0 * n);
      f_mean += C.transpose() * Vec3(0, 0, c.site.gravity_mps2) / (64.0 * n);
    }
    const Mat3 C1 = c.C0 * Eigen::AngleAxisd(c.rate_radps * c.d_s, c.axis_b).toRotationMatrix();
    const KalmanBlockModel m = kalman_block_model(c.C0, C1, w_mean, f_mean, c.site.w_ie_n(), c.d_s);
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
      const double h = 1e-5;
      ImuErrors ep, em;
      ep.k[j] = h;
      em.k[j] = -h;
      const Eigen::Matrix<double, 6, 1> col = (navigate_block(c, Vec3::Zero(), Vec3::Zero(), ep) -
                                               navigate_block(c, Vec3::Zero(), Vec3::Zero(), em)) /
                                              (2 * h);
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
