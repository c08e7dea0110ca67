// The separated (discrete) calibration the paper compares against
// (calib/README.md "Separated calibration"): accelerometer errors from the
// static windows against gravity projected with the turntable's reported
// angles; gyro errors from each rotation's integrated angle against the
// turntable's angle, Earth rate removed. It trusts the turntable, so its
// accuracy is limited by the turntable's angle errors.
#pragma once

#include "rig/base/imu_errors.h"
#include "rig/proto/run_format.h"

namespace rig {

struct SeparatedResult {
  ImuErrors estimate;              ///< SI
  ParamVec sigma;                  ///< from each least-squares fit's residuals, SI
  int static_windows = 0;          ///< used for the accelerometers
  int rotations = 0;               ///< used for the gyros
  double accel_residual_mps2 = 0;  ///< RMS residual sigma of the accelerometer fit
  double gyro_residual_rad = 0;    ///< RMS residual sigma of the gyro fit (integrated angle)
};

/// Reported table angles at t_s (rad), linearly interpolated, clamped.
Vec3 table_angles_at(const std::vector<TableSample>& table, double t_s);

/// Throws InputError when the run cannot support it (multi-axis rotations,
/// too few windows, unobservable parameters).
SeparatedResult solve_separated(const Run& run);

}  // namespace rig
