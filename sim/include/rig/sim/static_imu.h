// A resting IMU: the scenario's IMU (its 21 true errors and its noise, see
// imu_model.h) mounted on the turntable held at a fixed position, for long
// navigation tests. The true increments are constant (the body is fixed to
// the Earth), so a sample costs one ImuModel::measure().
#pragma once

#include <cstdint>

#include "rig/proto/run_format.h"
#include "rig/sim/imu_model.h"
#include "rig/sim/scenario.h"

namespace rig::sim {

class StaticImu {
 public:
  /// Table at (outer, middle, inner) = angles (rad) under scenario `s`;
  /// random streams from `seed` (same seed, same samples).
  StaticImu(const Scenario& s, uint64_t seed, const Vec3& table_angles_rad = Vec3::Zero());

  /// The next measured sample, every 1 / imu_rate_hz from t = 1 / rate.
  ImuSample next() noexcept {
    ++n_;
    Vec3 dtheta = dtheta_true_b_, dv = dv_true_b_;
    model_.measure(dt_, dtheta, dv);
    return ImuSample{static_cast<double>(n_) * dt_, dtheta, dv};
  }
  const Mat3& C_bn_true() const { return C_bn_; }  ///< body to ENU
  const Site& site() const { return site_; }       ///< as the IMU senses it
  double dt_s() const { return dt_; }

 private:
  ImuModel model_;
  Site site_;
  Mat3 C_bn_;
  double dt_;
  Vec3 dtheta_true_b_, dv_true_b_;
  int64_t n_ = 0;
};

}  // namespace rig::sim
