#include <gtest/gtest.h>

#include "rig/calib/navigator.h"
#include "synthetic_run.h"

using namespace rig;

// GIVEN a level IMU at 45 deg N on a resting table, perfect sensors
// WHEN 300 s of 200 Hz increments are navigated
// THEN velocity stays below 2e-8 m/s and the attitude below 1e-5 arcsec
TEST(Navigator, StaticPerfectSensorsStayAtRest) {
  Site site;
  NavigatorConfig cfg;
  cfg.site = site;
  Navigator nav(cfg);
  const Mat3 C_bn = Rz(0.3) * Rx(0.2) * Ry(-0.1);
  nav.start(C_bn);
  const double dt = 1.0 / 200;
  const Vec3 dtheta = C_bn.transpose() * site.w_ie_n() * dt;
  const Vec3 dv = C_bn.transpose() * Vec3(0, 0, site.gravity_mps2) * dt;
  for (int i = 0; i < 300 * 200; ++i) nav.update(dtheta, dv, dt);
  // Identical inputs every sample make the double rounding of the attitude
  // update systematic: ~1e-16 rad a sample, 6e-12 rad after 60000.
  EXPECT_LT(nav.v_n().norm(), 2e-8);
  const double att_err = rotvec_from_dcm(nav.C_bn() * C_bn.transpose()).norm();
  EXPECT_LT(att_err, 1e-5 * kArcsec);
}

// GIVEN exact increments of a 90 deg turn at 1 deg/s about a tilted body axis
// WHEN navigated from the true attitude
// THEN the final attitude matches the truth to 1e-9 rad and the velocity
//      returns to rest (below 2e-8 m/s)
TEST(Navigator, ConstantRateTurnIsExact) {
  test::SyntheticConfig cfg;
  cfg.rate_hz = 200;
  cfg.align_s = 1;
  cfg.dwell_s = 1;
  test::SyntheticPosition p;
  p.C_bn = Rz(0.4) * Ry(0.3);
  const Vec3 axis = Vec3(1, -0.5, 0.3).normalized();
  p.rotations.push_back({axis, kPi / 2});
  const rig::Run run = test::make_synthetic_run(cfg, {p});
  NavigatorConfig nc;
  nc.site = cfg.site;
  Navigator nav(nc);
  nav.start(p.C_bn);
  double t_prev = 0;
  for (const auto& s : run.imu) {
    nav.update(s.dtheta_b, s.dv_b, s.t_s - t_prev);
    t_prev = s.t_s;
  }
  // Truth at the end: the turn, with the nav frame fixed to the Earth.
  const Mat3 C_true = p.C_bn * Eigen::AngleAxisd(kPi / 2, axis).toRotationMatrix();
  EXPECT_LT(rotvec_from_dcm(nav.C_bn() * C_true.transpose()).norm(), 1e-9);
  EXPECT_LT(nav.v_n().norm(), 2e-8);
}

TEST(Navigator, SmallRotvecSeriesMatchesTrig) {
  for (double a : {1e-9, 1e-5, 1e-3, 9e-3, 0.02, 0.5}) {
    const Vec3 phi = a * Vec3(0.3, -0.8, 0.52).normalized();
    const Quat q1 = quat_from_small_rotvec(phi);
    const Quat q2(Eigen::AngleAxisd(a, phi.normalized()));
    EXPECT_LT((q1.coeffs() - q2.coeffs()).norm(), 3e-16 + 1e-15 * a) << a;
  }
}
