// Test-only generator of exact rig-run/1 data, independent of the emulator:
// a static IMU that is turned about body-fixed axes at constant rate (rate
// steps, no ramps). Increments are Gauss-Legendre integrals of the closed-form
// w_ib_b(t) and f_b(t) with Earth rate, so the calib tests check the solver
// against physics written separately from sim/.
#pragma once

#include <random>
#include <vector>

#include "rig/base/imu_errors.h"
#include "rig/proto/run_format.h"

namespace rig::test {

struct SyntheticRotation {
  Vec3 axis_b;       ///< rotation axis, body at the rotation start (unit)
  double angle_rad;  ///< signed angle
};

/// One position: the attitude the IMU is put in (C_bn), then rotations.
struct SyntheticPosition {
  Mat3 C_bn;
  std::vector<SyntheticRotation> rotations;
};

struct SyntheticConfig {
  Site site;
  double rate_hz = 50;
  double align_s = 60, dwell_s = 60, rate_radps = kDeg;  // 1 deg/s
  ImuErrors errors;
  double accel_noise_1s = 0, gyro_noise_1s = 0;  ///< 1-sigma of the 1-s average (m/s^2, rad/s)
  unsigned seed = 1;
};

inline rig::Run make_synthetic_run(const SyntheticConfig& cfg,
                                   const std::vector<SyntheticPosition>& positions) {
  rig::Run run;
  run.info.site = cfg.site;
  run.info.imu_rate_hz = cfg.rate_hz;
  run.info.gravity_given = run.info.earth_rate_given = true;
  const double dt = 1.0 / cfg.rate_hz;
  const ErrorApplier err(cfg.errors);
  std::mt19937_64 rng(cfg.seed);
  std::normal_distribution<double> nd(0.0, 1.0);
  const double sg = cfg.gyro_noise_1s * std::sqrt(dt), sa = cfg.accel_noise_1s * std::sqrt(dt);
  const Vec3 w_ie_n = cfg.site.w_ie_n(), g_up(0, 0, cfg.site.gravity_mps2);
  long k = 0;  // sample index; sample k ends at (k+1) dt
  // Attitude as a function of time within a segment: C_bn(t) = C0 * R(axis, rate*(t - t0)).
  auto emit = [&](const Mat3& C0, const Vec3& axis, double rate, double t0, double t_end) {
    // Gauss-Legendre 4 points on each sample interval.
    static const double xg[4] = {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563,
                                 0.8611363115940526};
    static const double wg[4] = {0.3478548451374538, 0.6521451548625461, 0.6521451548625461,
                                 0.3478548451374538};
    while ((k + 1) * dt <= t_end + 1e-9) {
      const double ta = k * dt, tb = (k + 1) * dt;
      Vec3 th = Vec3::Zero(), dv = Vec3::Zero();
      for (int q = 0; q < 4; ++q) {
        const double t = 0.5 * (ta + tb) + 0.5 * (tb - ta) * xg[q];
        const Mat3 C = C0 * Eigen::AngleAxisd(rate * (t - t0), axis).toRotationMatrix();
        th += 0.5 * dt * wg[q] * (rate * axis + C.transpose() * w_ie_n);
        dv += 0.5 * dt * wg[q] * (C.transpose() * g_up);
      }
      ImuSample s{tb, err.dtheta(th, dt), err.dv(dv, dt)};
      if (sg > 0 || sa > 0)
        for (int i = 0; i < 3; ++i) {
          s.dtheta_b[i] += sg * nd(rng);
          s.dv_b[i] += sa * nd(rng);
        }
      run.imu.push_back(s);
      ++k;
    }
  };
  double t = 0;
  int step = 0;
  for (const auto& pos : positions) {
    Mat3 C = pos.C_bn;
    double align_start = t;
    emit(C, Vec3::UnitX(), 0.0, t, t + cfg.align_s);
    t += cfg.align_s;
    for (const auto& rot : pos.rotations) {
      const double T = std::abs(rot.angle_rad) / cfg.rate_radps;
      const double rate = rot.angle_rad > 0 ? cfg.rate_radps : -cfg.rate_radps;
      // Rotations start and end on the sample grid so the rate steps fall on
      // sample boundaries (T is rounded to whole samples, angle kept exact).
      const double Tq = std::round(T * cfg.rate_hz) / cfg.rate_hz;
      const double rq = rot.angle_rad / Tq;
      (void)rate;
      emit(C, rot.axis_b.normalized(), rq, t, t + Tq);
      const Mat3 C_end =
          C * Eigen::AngleAxisd(rot.angle_rad, rot.axis_b.normalized()).toRotationMatrix();
      StepWindow w;
      w.step = ++step;
      w.align_start_s = align_start;
      w.rotate_start_s = t;
      w.rotate_end_s = t + Tq;
      w.dwell_end_s = t + Tq + cfg.dwell_s;
      emit(C_end, Vec3::UnitX(), 0.0, w.rotate_end_s, w.dwell_end_s);
      run.steps.push_back(w);
      align_start = w.rotate_end_s;
      t = w.dwell_end_s;
      C = C_end;
    }
  }
  run.table.push_back(TableSample{0.0, Vec3::Zero()});
  run.table.push_back(TableSample{t, Vec3::Zero()});
  return run;
}

/// The paper's equal-interval plan (Table 1) as synthetic positions: the
/// outer axis is body x of Rz(alpha) Ry(beta) expressed in body.
inline std::vector<SyntheticPosition> paper_plan_positions(double psi0 = 0) {
  const double alpha[4] = {215.2644, 144.7356, 215.2644, 144.7356};
  const double beta[4] = {225, 315, 45, 135};
  std::vector<SyntheticPosition> out;
  for (int i = 0; i < 4; ++i) {
    SyntheticPosition p;
    const Mat3 C_gimbal = Rz(alpha[i] * kDeg) * Ry(beta[i] * kDeg);
    p.C_bn = Rz(psi0) * C_gimbal;
    const Vec3 outer_b = C_gimbal.transpose() * Vec3::UnitX();
    for (int j = 0; j < 4; ++j) p.rotations.push_back({outer_b, kPi / 2});
    out.push_back(p);
  }
  return out;
}

/// The paper's Table 2 preset errors, SI.
inline ImuErrors paper_errors() {
  ImuErrors e;
  auto& k = e.k;
  k[dKax] = 200 * kPpm;
  k[dKay] = 400 * kPpm;
  k[dKaz] = -300 * kPpm;
  k[Bax] = 600 * kMicroG;
  k[Bay] = 200 * kMicroG;
  k[Baz] = -300 * kMicroG;
  k[Mayx] = k[Mazx] = k[Mazy] = 2 * kArcmin;
  k[dKgx] = 600 * kPpm;
  k[dKgy] = -300 * kPpm;
  k[dKgz] = 100 * kPpm;
  k[Bgx] = -0.7 * kDegPerHour;
  k[Bgy] = 0.2 * kDegPerHour;
  k[Bgz] = 0.5 * kDegPerHour;
  k[Mgxy] = k[Mgxz] = k[Mgyx] = k[Mgyz] = k[Mgzx] = k[Mgzy] = 5 * kArcmin;
  return e;
}

}  // namespace rig::test
