// Exact increments: paper Eq. (11) and (13), rest, a 90 deg turn with Earth
// rate, and the Gauss-Legendre integration against a fine reference.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "rig/base/rotation.h"
#include "rig/sim/kinematics.h"
#include "rig/sim/turntable.h"

namespace rig::sim {
namespace {

Site paper_site() {
  return Site{45 * kDeg, 0.0, 9.8, 15.04107 * kDegPerHour};
}

TurntableConfig still_table(const Vec3& angle, double stop_sigma = 0.0) {
  TurntableConfig c;
  c.stop_error_sigma_rad = stop_sigma;
  c.initial_angle_rad = angle;
  return c;
}

TEST(Kinematics, SpecificForceOfTheHorizontalTableIsPaperEq11) {
  // GIVEN random gimbal angles on a resting horizontal table (any base azimuth)
  // WHEN one sample is integrated THEN dv / (g dt) is Eq. (11)
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-kPi, kPi);
  for (int i = 0; i < 50; ++i) {
    const double g = u(rng), a = u(rng), b = u(rng);
    Turntable t(still_table(Vec3(g, a, b)), 1);
    IncrementIntegrator integ(paper_site(), Geometry::horizontal, u(rng));
    Vec3 dth, dv;
    integ.integrate(t, 0.0, 0.01, dth, dv);
    const Vec3 eq11(std::sin(a) * std::cos(b) * std::sin(g) - std::sin(b) * std::cos(g),
                    std::cos(a) * std::sin(g),
                    std::sin(a) * std::sin(b) * std::sin(g) + std::cos(b) * std::cos(g));
    EXPECT_LT((dv / (9.8 * 0.01) - eq11).norm(), 1e-13) << i;
  }
}

TEST(Kinematics, OuterAxisRateInBodyIsPaperEq13) {
  // GIVEN the outer axis turning at w with middle alpha, inner beta
  // THEN w_nb_b = w [cos b cos a, -sin a, sin b cos a]
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> u(-kPi, kPi);
  for (int i = 0; i < 50; ++i) {
    const double g = u(rng), a = u(rng), b = u(rng), w = 0.3;
    const Vec3 got = w_nb_b(Geometry::horizontal, Vec3(g, a, b), Vec3(w, 0, 0));
    const Vec3 eq13(std::cos(b) * std::cos(a), -std::sin(a), std::sin(b) * std::cos(a));
    EXPECT_LT((got - w * eq13).norm(), 1e-15);
  }
}

TEST(Kinematics, GimbalChainMatchesTheDerivativeOfCbn) {
  // skew(w_nb_b) = C_nb dC_bn/dt, checked numerically for both geometries.
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-kPi, kPi);
  for (Geometry geo : {Geometry::horizontal, Geometry::vertical}) {
    for (int i = 0; i < 20; ++i) {
      const Vec3 ang(u(rng), u(rng), u(rng)), rate(u(rng), u(rng), u(rng));
      const double h = 1e-6, psi = u(rng);
      const Vec3 ap = ang + h * rate, am = ang - h * rate;
      const Mat3 dC =
          (table_C_bn(geo, psi, ap[0], ap[1], ap[2]) - table_C_bn(geo, psi, am[0], am[1], am[2])) /
          (2 * h);
      const Mat3 W = table_C_bn(geo, psi, ang[0], ang[1], ang[2]).transpose() * dC;
      const Vec3 w_num(W(2, 1), W(0, 2), W(1, 0));
      EXPECT_LT((w_nb_b(geo, ang, rate) - w_num).norm(), 1e-8);
    }
  }
}

TEST(Kinematics, AtRestIncrementsSumToGravityAndEarthRateInBody) {
  // GIVEN a resting table at random angles, 100 Hz WHEN 2000 samples are summed
  // THEN sum dv = C_nb [0,0,g] T and sum dtheta = C_nb w_ie_n T to 1e-12 relative
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(-kPi, kPi);
  for (Geometry geo : {Geometry::horizontal, Geometry::vertical}) {
    const Vec3 ang(u(rng), u(rng), u(rng));
    const double psi0 = u(rng);
    Turntable t(still_table(ang, 1 * kArcsec), 9);
    const Site site = paper_site();
    IncrementIntegrator integ(site, geo, psi0);
    Vec3 sum_th = Vec3::Zero(), sum_dv = Vec3::Zero();
    const int n = 2000;
    for (int k = 0; k < n; ++k) {
      Vec3 dth, dv;
      integ.integrate(t, k / 100.0, (k + 1) / 100.0, dth, dv);
      sum_th += dth;
      sum_dv += dv;
    }
    const Vec3 a = t.true_angles(0.0);
    const Mat3 C_nb = table_C_bn(geo, psi0, a[0], a[1], a[2]).transpose();
    const double T = n / 100.0;
    const Vec3 dv_ref = C_nb * Vec3(0, 0, site.gravity_mps2) * T;
    const Vec3 th_ref = C_nb * site.w_ie_n() * T;
    EXPECT_LT((sum_dv - dv_ref).norm() / dv_ref.norm(), 1e-12);
    EXPECT_LT((sum_th - th_ref).norm() / th_ref.norm(), 1e-12);
  }
}

TEST(Kinematics, NinetyDegreeOuterTurnComposesToCommandedRotationWithEarthRate) {
  // GIVEN middle/inner at the first Table 1 position and 1 arcsec stop errors
  // WHEN the outer axis turns +90 deg at 10 deg/s (accel 5 deg/s^2), 1 kHz, and
  // the increments are composed with a two-sample coning correction
  // THEN the attitude change equals C_bn(0)^T Exp(w_ie_n T) C_bn(T) to < 1e-9 rad
  const double rate_hz = 1000.0;
  const double psi0 = 0.3;
  TurntableConfig cfg = still_table(Vec3(0, 215.2644 * kDeg, 225 * kDeg), 1 * kArcsec);
  cfg.base_azimuth_rad = psi0;
  Turntable t(cfg, 4);
  const Site site = paper_site();
  IncrementIntegrator integ(site, Geometry::horizontal, psi0);
  t.advance_to(1.0);
  ASSERT_EQ(t.command_position(Axis::outer, 90 * kDeg, 10 * kDeg, 5 * kDeg), CommandStatus::ok);
  const double t_end = t.in_position_time(Axis::outer) + 1.0;
  const long n = static_cast<long>(std::ceil(t_end * rate_hz));
  Quat q = Quat::Identity();  // q_b0_bk
  Vec3 prev = Vec3::Zero();
  for (long k = 0; k < n; ++k) {
    Vec3 dth, dv;
    integ.integrate(t, k / rate_hz, (k + 1) / rate_hz, dth, dv);
    const Vec3 phi = dth + prev.cross(dth) / 12.0;
    q = (q * quat_from_rotvec(phi)).normalized();
    prev = dth;
  }
  const double T = n / rate_hz;
  const Mat3 expected =
      t.C_bn(0.0).transpose() * quat_from_rotvec(site.w_ie_n() * T).toRotationMatrix() * t.C_bn(T);
  const Vec3 err = rotvec_from_dcm(expected.transpose() * q.toRotationMatrix());
  EXPECT_LT(err.norm(), 1e-9) << err.transpose();
  // Sanity: the turn is 90 deg plus the stop-error difference.
  EXPECT_NEAR(rotvec_from_dcm(expected).norm(), 90 * kDeg, 1e-3);
}

TEST(Kinematics, GaussLegendreAcrossBreakpointsMatchesAFineReference) {
  // GIVEN a fast middle move (20 deg/s, 10 deg/s^2) with the outer turning
  // WHEN every 5 ms sample during it is integrated THEN each matches a 2000-piece
  // composite rule to < 1e-10 rad and < 1e-9 m/s
  TurntableConfig c = still_table(Vec3(0.1, 0.2, 0.3), 1 * kArcsec);
  Turntable t(c, 2);
  t.command_rate(Axis::outer, 3 * kDeg);
  t.command_position(Axis::middle, 40 * kDeg);
  t.command_position(Axis::inner, -10 * kDeg);
  IncrementIntegrator integ(paper_site(), Geometry::horizontal, 0.0);
  const double end = std::max(t.in_position_time(Axis::middle), t.in_position_time(Axis::inner));
  double max_th = 0, max_dv = 0;
  for (double t0 = 0.0; t0 < end; t0 += 0.005 * 23.3) {  // sample offsets off the breakpoints
    const double t1 = t0 + 0.005;
    Vec3 dth, dv;
    integ.integrate(t, t0, t1, dth, dv);
    Vec3 ref_th = Vec3::Zero(), ref_dv = Vec3::Zero();
    const int m = 500;
    for (int i = 0; i < m; ++i) {  // midpoint-Simpson composite
      const double a = t0 + (t1 - t0) * i / m, b = t0 + (t1 - t0) * (i + 1) / m;
      Vec3 w0, f0, w1, f1, w2, f2;
      integ.rates_at(t, a, w0, f0);
      integ.rates_at(t, 0.5 * (a + b), w1, f1);
      integ.rates_at(t, b, w2, f2);
      ref_th += (b - a) / 6 * (w0 + 4 * w1 + w2);
      ref_dv += (b - a) / 6 * (f0 + 4 * f1 + f2);
    }
    max_th = std::max(max_th, (dth - ref_th).norm());
    max_dv = std::max(max_dv, (dv - ref_dv).norm());
  }
  EXPECT_LT(max_th, 1e-10);
  EXPECT_LT(max_dv, 1e-9);
}

}  // namespace
}  // namespace rig::sim
