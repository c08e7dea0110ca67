// Static navigation test (the paper's 24-h check of a calibration): a
// resting IMU of known attitude is compensated with a calibration, aligned
// on its first window, then navigated as a free inertial system
// (PositionMode::free: Earth rate, Coriolis, transport rate). The attitude
// error phi_n (computed C_bn = (I - [phi_n x]) C_bn_true) and the
// horizontal velocity are tracked; their maxima score the calibration.
// Samples are fed one at a time; memory is the alignment window plus the
// decimated time series.
#pragma once

#include <memory>
#include <vector>

#include "rig/base/earth.h"
#include "rig/base/imu_errors.h"
#include "rig/proto/run_format.h"

namespace rig {

struct NavTestConfig {
  Site site;                          ///< as the IMU senses it
  Mat3 C_bn_true = Mat3::Identity();  ///< true attitude of the resting IMU (body to ENU)
  double align_s = 300.0;             ///< alignment window at the start (s)
  bool fine_alignment = true;         ///< levelling + gyrocompass loop after coarse
  double eval_period_s = 1.0;         ///< errors are evaluated this often for the maxima (s)
  double record_period_s = 10.0;      ///< one series point this often (s)
};

/// One point of the decimated series.
struct NavTestPoint {
  double t_s = 0;             ///< time since navigation started (s)
  Vec3 phi_n = Vec3::Zero();  ///< attitude error, nav E, N, U (rad)
  Vec3 v_n = Vec3::Zero();    ///< velocity (the error: truth is zero), nav (m/s)
};

/// Maxima of |error| since navigation started.
struct NavTestMax {
  double att_x_rad = 0;  ///< about East (rad)
  double att_y_rad = 0;  ///< about North (rad)
  double att_z_rad = 0;  ///< about Up: heading (rad)
  double vel_h_mps = 0;  ///< horizontal speed (m/s)
};

class StaticNavTest {
 public:
  StaticNavTest(const NavTestConfig& cfg, const Compensator& comp);
  ~StaticNavTest();
  StaticNavTest(StaticNavTest&&) noexcept;
  StaticNavTest& operator=(StaticNavTest&&) noexcept;

  /// One measured sample (uncompensated); time must increase.
  void add(const ImuSample& s);
  bool navigating() const;
  double navigated_s() const;  ///< time since navigation started (s)
  const NavTestMax& max() const;
  const std::vector<NavTestPoint>& series() const;
  /// Attitude right after alignment (body to ENU); valid once navigating.
  const Mat3& aligned_C_bn() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Attitude error of a computed C_bn against the truth: phi_n with
/// C_bn = (I - [phi_n x]) C_bn_true (rad).
inline Vec3 attitude_error_n(const Mat3& C_bn, const Mat3& C_bn_true) {
  return rotvec_from_dcm(C_bn_true * C_bn.transpose());
}

}  // namespace rig
