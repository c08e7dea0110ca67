#include <gtest/gtest.h>

#include "rig/calib/step_observation.h"
#include "synthetic_run.h"

using namespace rig;

namespace {
/// A step run with a random attitude and a rotation about a random axis.
std::vector<test::SyntheticPosition> one_step(unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  test::SyntheticPosition p;
  p.C_bn = Rz(3 * u(rng)) * Rx(3 * u(rng)) * Ry(3 * u(rng));
  p.rotations.push_back({Vec3(u(rng), u(rng), u(rng)).normalized(), kPi / 2 * (1 + 0.5 * u(rng))});
  return {p};
}
}  // namespace

// The analytic observation block (linear error model propagated along the
// navigated trajectory) against the navigator itself: perturb one parameter
// in the data, re-align, re-navigate, re-fit, difference the Y2.
// GTSAM habit: every analytic Jacobian is checked numerically.
TEST(Observation, PhiMatchesNumericalDerivativeOfNavigator) {
  for (unsigned seed : {1u, 2u, 3u}) {
    test::SyntheticConfig cfg;
    cfg.rate_hz = 50;
    cfg.align_s = 60;
    cfg.dwell_s = 60;
    cfg.site.latitude_rad = (20.0 + 15 * seed) * kDeg;
    const auto plan = one_step(seed);
    const rig::Run base = test::make_synthetic_run(cfg, plan);
    const StepObservation o0 = observe_step(base, base.steps[0], Compensator());
    for (int j = 0; j < kNumParams; ++j) {
      const double h = (param_kind(j) == ParamKind::gyro_bias    ? 0.05 * kDegPerHour
                        : param_kind(j) == ParamKind::accel_bias ? 50 * kMicroG
                                                                 : 50 * kPpm);
      Vec3 y[2];
      for (int sgn = 0; sgn < 2; ++sgn) {
        test::SyntheticConfig c = cfg;
        c.errors.k[j] = sgn ? h : -h;
        const rig::Run r = test::make_synthetic_run(c, plan);
        y[sgn] = observe_step(r, r.steps[0], Compensator()).fit.Y2();
      }
      const Vec3 numeric = (y[1] - y[0]) / (2 * h);
      const Vec3 analytic = o0.Phi.col(j);
      const double scale = std::max(o0.Phi.col(j).norm(), 1e-3 * o0.Phi.norm() / 21);
      EXPECT_LT((numeric - analytic).norm(), 2e-3 * scale)
          << "seed " << seed << " param " << kParamNames[j] << "\n numeric " << numeric.transpose()
          << "\n analytic " << analytic.transpose();
    }
  }
}

// GIVEN a noise-free static window with sensor errors
// THEN the alignment's attitude error equals the linearised prediction
//      (tilt from the accelerometer errors, heading from the east gyro error)
TEST(Observation, AlignmentErrorMatchesSensitivity) {
  test::SyntheticConfig cfg;
  cfg.errors = test::paper_errors();
  cfg.errors.k[Bgx] = 0.01 * kDegPerHour;  // small enough to stay linear
  cfg.errors.k[Bgy] = 0.01 * kDegPerHour;
  cfg.errors.k[Bgz] = 0.005 * kDegPerHour;
  test::SyntheticPosition p;
  p.C_bn = Rz(0.7) * Rx(0.4) * Ry(-1.1);
  p.rotations.push_back({Vec3::UnitX(), kPi / 2});
  const rig::Run run = test::make_synthetic_run(cfg, {p});
  const SampleRange r = samples_inside(run.imu, first_prev_t(run), run.steps[0].align_start_s,
                                       run.steps[0].rotate_start_s);
  for (bool fine : {false, true}) {
    const AlignmentResult a = align_static(std::span(run.imu).subspan(r.begin, r.size()),
                                           first_prev_t(run), Compensator(), cfg.site, fine);
    // computed = (I - phi x) true  =>  phi = -rotvec(computed * true^T)
    const Vec3 phi = -rotvec_from_dcm(a.C_bn * p.C_bn.transpose());
    const Vec3 predicted = alignment_sensitivity(a, cfg.site) * cfg.errors.k;
    EXPECT_LT((phi - predicted).norm(), 0.01 * predicted.norm() + 0.01 * kArcsec)
        << "fine=" << fine << " phi " << (phi / kArcsec).transpose() << " arcsec, predicted "
        << (predicted / kArcsec).transpose();
  }
}

// GIVEN perfect sensors and noise of 10 ug / 0.01 deg/h (1-s average)
// THEN the static alignment reaches the tilt and heading accuracy the
//      noise allows (reported in the issue note)
TEST(Observation, AlignmentAccuracyOnNoisyData) {
  test::SyntheticConfig cfg;
  cfg.rate_hz = 100;
  cfg.align_s = 300;
  cfg.dwell_s = 1;
  cfg.accel_noise_1s = 10 * kMicroG;
  cfg.gyro_noise_1s = 0.01 * kDegPerHour;
  double tilt2 = 0, head2 = 0;
  const int n = 10;
  for (int s = 0; s < n; ++s) {
    cfg.seed = 100 + s;
    test::SyntheticPosition p;
    p.C_bn = Rz(0.3 * s) * Rx(0.2) * Ry(0.1 * s);
    p.rotations.push_back({Vec3::UnitX(), 0.1});
    const rig::Run run = test::make_synthetic_run(cfg, {p});
    const SampleRange r =
        samples_inside(run.imu, first_prev_t(run), 0, run.steps[0].rotate_start_s);
    const AlignmentResult a = align_static(std::span(run.imu).subspan(r.begin, r.size()),
                                           first_prev_t(run), Compensator(), cfg.site);
    const Vec3 phi = -rotvec_from_dcm(a.C_bn * p.C_bn.transpose());
    tilt2 += phi.head<2>().squaredNorm() / 2;
    head2 += phi.z() * phi.z();
  }
  const double tilt_rms = std::sqrt(tilt2 / n), head_rms = std::sqrt(head2 / n);
  std::printf(
      "alignment on 300 s, 10 ug / 0.01 deg/h: tilt RMS %.3f arcsec, heading RMS %.2f arcsec\n",
      tilt_rms / kArcsec, head_rms / kArcsec);
  // Expected: tilt ~ 10e-6/sqrt(300) rad ~ 0.12 arcsec; heading ~ 0.01/sqrt(300)/(15.04 cos45) rad
  // ~ 11 arcsec.
  EXPECT_LT(tilt_rms, 0.5 * kArcsec);
  EXPECT_LT(head_rms, 40 * kArcsec);
}
