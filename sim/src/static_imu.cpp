// A resting IMU; see static_imu.h.
#include "rig/sim/static_imu.h"

namespace rig::sim {

StaticImu::StaticImu(const Scenario& s, uint64_t seed, const Vec3& a)
    : model_(s.errors, s.noise, seed),
      site_(s.resolved_site()),
      C_bn_(table_C_bn(s.geometry, s.base_azimuth_rad, a[0], a[1], a[2])),
      dt_(1.0 / s.imu_rate_hz) {
  // At rest on the Earth: w_ib_b = C_nb w_ie_n, f_b = -C_nb g_n, constant.
  const Mat3 C_nb = C_bn_.transpose();
  dtheta_true_b_ = C_nb * site_.w_ie_n() * dt_;
  dv_true_b_ = -(C_nb * site_.g_n()) * dt_;
}

}  // namespace rig::sim
