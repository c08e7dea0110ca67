// Analytic motion profiles of one turntable axis: piecewise constant
// acceleration, so angle, rate and acceleration are closed-form
// polynomials of time inside each segment. See sim/README.md "Turntable".
// In rig_base because a plan's nominal trajectory is made of them: the
// emulated table (rig_sim) and rigcal plan's Phi (rig_calib) both use them.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

namespace rig {

/// One piece of an axis trajectory, valid from t0_s until the next
/// segment's t0_s (the last one forever). With tau = t - t0_s:
///   nominal(t) = angle0 + rate0 tau + accel tau^2 / 2   (what the drive tracks)
///   offset(t)  = offset0 + offset_rate tau               (stop error, true - nominal)
///   true(t)    = nominal(t) + offset(t)
struct MotionSegment {
  double t0_s = 0.0;               ///< start, simulated time (s)
  double angle0_rad = 0.0;         ///< nominal angle at t0 (rad)
  double rate0_radps = 0.0;        ///< nominal rate at t0 (rad/s)
  double accel_radps2 = 0.0;       ///< nominal acceleration, constant (rad/s^2)
  double offset0_rad = 0.0;        ///< stop error at t0 (rad)
  double offset_rate_radps = 0.0;  ///< its rate of change (rad/s)

  double nominal_angle(double t) const {
    const double tau = t - t0_s;
    return angle0_rad + tau * (rate0_radps + 0.5 * accel_radps2 * tau);
  }
  double nominal_rate(double t) const { return rate0_radps + accel_radps2 * (t - t0_s); }
  double offset(double t) const { return offset0_rad + offset_rate_radps * (t - t0_s); }
  double true_angle(double t) const { return nominal_angle(t) + offset(t); }
  double true_rate(double t) const { return nominal_rate(t) + offset_rate_radps; }
  bool is_static() const {
    return rate0_radps == 0.0 && accel_radps2 == 0.0 && offset_rate_radps == 0.0;
  }
};

/// Up to four segments computed by a planner; the last one is the final
/// state (at rest, or at constant rate) and lasts forever.
struct PlannedProfile {
  std::array<MotionSegment, 4> seg{};
  int count = 0;
  double end_s = 0.0;  ///< time the motion ends (rest reached / rate reached) (s)
};

/// Moves from (angle0, rate0) at t0 to rest at `target` with |rate| <=
/// max_rate and |accel| <= max_accel (trapezoid, or triangle when short).
/// Offsets are left zero. Angles (rad), rates (rad/s), accel (rad/s^2).
PlannedProfile plan_move(double t0_s, double angle0_rad, double rate0_radps, double target_rad,
                         double max_rate_radps, double max_accel_radps2);

/// Changes the rate from rate0 to `rate` at max_accel, then keeps it.
PlannedProfile plan_rate(double t0_s, double angle0_rad, double rate0_radps, double rate_radps,
                         double max_accel_radps2);

/// Decelerates to rest at max_accel and holds wherever it stops.
PlannedProfile plan_stop(double t0_s, double angle0_rad, double rate0_radps,
                         double max_accel_radps2);

/// The trajectory of one axis: segments sorted by t0_s. Queries before the
/// first segment use the first one; callers prune what they no longer need.
class AxisTimeline {
 public:
  AxisTimeline() { segs_.reserve(16); }
  /// Starts at rest at `angle` with stop error `offset` at time t0.
  void reset(double t0_s, double angle_rad, double offset_rad);
  /// The segment in force at time t.
  const MotionSegment& at(double t_s) const {
    std::size_t i = segs_.size() - 1;
    while (i > 0 && segs_[i].t0_s > t_s) --i;
    return segs_[i];
  }
  /// Drops segments starting at or after t and appends `p` (which starts at t).
  void replace_from(double t_s, const PlannedProfile& p);
  /// Forgets segments that ended at or before t (keeps the one in force at t).
  void prune_before(double t_s) {
    std::size_t n = 0;
    while (n + 1 < segs_.size() && segs_[n + 1].t0_s <= t_s) ++n;
    if (n > 0) segs_.erase(segs_.begin(), segs_.begin() + static_cast<long>(n));
  }
  const std::vector<MotionSegment>& segments() const { return segs_; }

 private:
  std::vector<MotionSegment> segs_;
};

}  // namespace rig
