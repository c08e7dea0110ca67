// Noise characterisation of a recorded run (calib/README.md "Allan
// deviation"): the overlapping Allan deviation of each gyro and
// accelerometer axis, pooled over the run's static windows (alignment
// windows, dwells and the plan's static windows), and the IEEE Std 952 noise coefficients fitted to
// it: quantisation Q, angle / velocity random walk N, bias instability B
// and rate / acceleration random walk K, each with an approximate 95 %
// confidence interval. SI inside; allan_json() adds the IEEE units.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "rig/calib/figures.h"
#include "rig/proto/run_format.h"

namespace rig::calib {

/// The run's static windows (rig::StaticWindow: a stationary stretch of
/// sensor time, the samples whose interval lies inside): every dwell, every
/// alignment window that is not the previous step's dwell, and the plan's
/// static windows (static.csv, the longest); in time order.
std::vector<StaticWindow> static_windows(const Run& run);

/// One point of an Allan deviation curve.
struct AllanPoint {
  double tau_s = 0;      ///< cluster time (s)
  double adev = 0;       ///< Allan deviation (rad/s or m/s^2)
  double rel_error = 0;  ///< 1-sigma relative error of adev, 1 / sqrt(2 (K - 1))
  double clusters = 0;   ///< K: non-overlapping clusters of tau in the windows
};

/// An IEEE 952 coefficient (SI: Q rad | m/s, N rad/sqrt(s) | m/s/sqrt(s),
/// B rad/s | m/s^2, K rad/s/sqrt(s) | m/s^2/sqrt(s)).
struct NoiseCoefficient {
  double value = 0;
  double low = 0, high = 0;  ///< approximate 95 % interval
  /// The term is at least a quarter of the fitted Allan variance at some
  /// tau of the curve; otherwise `value` is only what the fit left it
  /// (an upper bound: `high`).
  bool visible = false;
  double tau_s = 0;  ///< where the term shows best (s)
};

struct NoiseCoefficients {
  NoiseCoefficient Q, N, B, K;
  /// sigma(tau) of the fitted model (SI rate units).
  double model_adev(double tau_s) const;
};

struct AxisAllan {
  std::vector<AllanPoint> curve;
  NoiseCoefficients coef;
};

struct AllanResult {
  double rate_hz = 0;
  int windows = 0;  ///< static windows used
  double longest_window_s = 0;
  double total_static_s = 0;
  std::array<AxisAllan, 3> gyro, accel;  ///< x, y, z
};

/// Overlapping Allan deviation of one axis from its increments (rad or m/s)
/// per window, sample period dt_s, at cluster sizes m = 1, 2, 3, 4, 6, 8, ...
/// (about three per octave) up to a third of the longest window.
std::vector<AllanPoint> overlapping_adev(std::vector<std::vector<double>> windows, double dt_s);

/// Fits sigma^2(tau) = 3 Q^2 / tau^2 + N^2 / tau + (2 ln 2 / pi) B^2 + K^2 tau / 3
/// (non-negative terms, weighted by each point's error, at least 10 %) and
/// reads each visible coefficient's interval at the point where it is known
/// best, widened by the fit's scatter; B is read from the curve there (its
/// flat bottom / 0.664), as IEEE 952 reads it.
NoiseCoefficients fit_noise_coefficients(const std::vector<AllanPoint>& curve);

/// Every axis of the run; throws InputError when the run has no static
/// window of at least `min_window_s`.
AllanResult allan_analysis(const Run& run, double min_window_s = 10.0);

/// rig-allan/1 JSON (calib/README.md): curves and coefficients in SI and in
/// IEEE units.
std::string allan_json(const AllanResult& r);

/// Log-log figure: gyro (deg/h) and accelerometer (ug) panels, each axis'
/// curve and the fitted slope lines (-1 Q, -1/2 N, 0 B, +1/2 K).
Figure allan_figure(const AllanResult& r, const std::string& title);

/// Human-readable table of the coefficients in IEEE units.
std::string allan_table(const AllanResult& r);

}  // namespace rig::calib
