// One IMU output: the increments over a sample interval (rig-run/1
// imu.csv row, the IMU CAN frames, the drivers' ImuSource).
#pragma once

#include "rig/base/rotation.h"

namespace rig {

/// Increments over (t_previous, t_s].
struct ImuSample {
  double t_s;     ///< end of the interval, sensor time (s)
  Vec3 dtheta_b;  ///< integral of w_ib_b over the interval, body (rad)
  Vec3 dv_b;      ///< integral of f_b over the interval, body (m/s)
};

}  // namespace rig
