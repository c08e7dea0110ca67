// Static self-alignment on a window of IMU samples (calib/README.md
// "Alignment"): coarse analytic alignment from the window's averaged
// increments, then a fine levelling + gyrocompass loop that navigates the
// window and removes the residual velocity slope (tilt) and north-velocity
// curvature (heading). Both converge to the same equilibrium, which the
// observation model linearises (alignment_sensitivity).
#pragma once

#include <span>

#include "rig/base/earth.h"
#include "rig/base/imu_errors.h"
#include "rig/calib/error_jacobian.h"
#include "rig/proto/run_format.h"

namespace rig {

struct AlignmentResult {
  Mat3 C_bn;              ///< aligned attitude C_l^n (body to ENU)
  Vec3 f_b;               ///< mean specific force over the window, body (m/s^2)
  Vec3 w_ib_b;            ///< mean angular rate over the window, body (rad/s)
  double duration_s = 0;  ///< summed sample intervals (s)
  int samples = 0;
};

/// C_bn from a mean specific force f_b (m/s^2) and rate w_ib_b (rad/s) at
/// rest: Up along f_b, East along w_ib_b x f_b. Throws InputError when the
/// two are parallel (at a pole) or f_b is zero.
Mat3 coarse_alignment(const Vec3& f_b, const Vec3& w_ib_b);

/// Aligns on `samples` (compensated with `comp`); dt of each sample is
/// t_s - previous t_s, the first using prev_t_s. `fine` adds the
/// levelling + gyrocompass loop.
AlignmentResult align_static(std::span<const ImuSample> samples, double prev_t_s,
                             const Compensator& comp, const Site& site, bool fine = true);

/// Sensitivity (3x21) of the alignment's attitude error phi_n (the computed
/// C_bn is (I - [phi x]) C_bn_true) to residual IMU errors dk, from the
/// equilibrium conditions: computed horizontal specific force zero and
/// computed east rate zero.
Mat3x21 alignment_sensitivity(const AlignmentResult& a, const Site& site);

/// The same equilibrium as maps from the window-mean sensor errors: the
/// attitude error is phi_n = M_w * dw_b + M_f * df_b, with dw_b (rad/s) and
/// df_b (m/s^2) the mean rate and specific-force errors, body.
struct AlignmentErrorMaps {
  Mat3 M_w;  ///< (rad) per (rad/s)
  Mat3 M_f;  ///< (rad) per (m/s^2)
};
AlignmentErrorMaps alignment_error_maps(const AlignmentResult& a, const Site& site);

}  // namespace rig
