// Is a run, and the calibration solved from it, fit to use? Outlier IMU
// samples, samples the IMU flagged unfit (calib/README.md "Quality
// checks") and the solver's gate: not
// converged, outliers, or a noise-model factor above kMaxNoiseModelFactor.
// `rigcal solve` refuses such a result (exit 3) unless forced; rigd should
// apply the same checks.
#pragma once

#include <string>
#include <vector>

#include "rig/proto/run_format.h"

namespace rig {

struct SystematicResult;
struct KalmanResult;

struct OutlierOptions {
  /// Static windows: a sample is an outlier when one channel's rate
  /// (increment / interval) is more than this many robust sigma
  /// (1.4826 * MAD about the window's median) from the median.
  double robust_k = 8.0;
  /// Every sample: |dtheta| / dt may exceed twice the fastest turn of the
  /// table (table.csv) plus the Earth rate by at most this (rad/s) ...
  double rate_margin_radps = 10.0 * kDeg;
  /// ... and |dv| / dt must lie in [low, high] * g (plus the centripetal
  /// acceleration of a 1 m lever arm at the rate limit).
  double specific_force_low_g = 0.5, specific_force_high_g = 1.5;
};

struct ImuOutlier {
  size_t index = 0;  ///< into Run::imu
  std::string what;  ///< the channel, its value and the limit it breaks
};

/// Samples no resting or turning IMU on the table can have measured, in
/// index order. A run with outliers is not calibrated without --force.
std::vector<ImuOutlier> find_imu_outliers(const Run& run, const OutlierOptions& opt = {});

/// "imu.csv:LINE: what".
std::string describe_outlier(const Run& run, const ImuOutlier& o);

/// At most this many outliers are described (printed, kept in
/// calibration.json or rigd's outcome.json); the rest are counted.
inline constexpr size_t kOutliersListed = 20;

/// describe_outlier() of the first kOutliersListed outliers.
std::vector<std::string> describe_outliers(const Run& run, const std::vector<ImuOutlier>& outliers);

/// Replaces each outlier's increments by its nearest good neighbours' mean
/// rate times its interval (what `--force` solves with).
void replace_imu_outliers(Run& run, const std::vector<ImuOutlier>& outliers);

/// The IMU's own verdict: each imu_status.csv row (or capture run) of
/// samples flagged unfit (proto::imu::kStatusUnfit: a fault, a clipped
/// increment, warm-up) that overlaps a step, from its alignment to the end
/// of its dwell, described as "imu_status.csv:LINE: ...". A run with such
/// samples is not calibrated without --force (which uses them as recorded).
std::vector<std::string> find_unfit_imu_samples(const Run& run);

/// Above this noise-model factor the systematic result is refused: the
/// white-noise model does not explain the Y2 residuals by far (a disturbed
/// run, outliers the detector missed, a wrong site). Bias instability is
/// not in the model and raises the factor on honest runs: 160 emulated
/// paper runs with Gauss-Markov bias instability up to 3x the 1-s white
/// noise reached 32.3 (calib/README.md "Quality checks"); 50 leaves 1.5x.
inline constexpr double kMaxNoiseModelFactor = 50.0;

/// A Y2 residual (RMS per degree of freedom) below this is an exact fit
/// (noise-free emulated data, 1e-3 ug): the noise-model factor is not checked.
inline constexpr double kExactFitResidual_mps2 = 1e-8;

/// Why the systematic result must not be used as it is (not converged,
/// noise-model factor too high); empty when it may. Outliers are the
/// caller's to add (find_imu_outliers runs before the solve).
std::vector<std::string> solve_problems(const SystematicResult& r);
/// The same for the Kalman estimator: its feedback iterations did not
/// converge. (A diverging filter or an unobservable term set is refused by
/// solve_kalman itself, with InputError.)
std::vector<std::string> solve_problems(const KalmanResult& r);

}  // namespace rig
