// Trapezoidal motion planning; see motion_profile.h.
#include "rig/base/motion_profile.h"

#include <algorithm>
#include <cmath>

namespace rig {

namespace {
void push(PlannedProfile& p, double t0, double angle0, double rate0, double accel) {
  p.seg[p.count++] = MotionSegment{t0, angle0, rate0, accel, 0.0, 0.0};
}
}  // namespace

PlannedProfile plan_move(double t0, double angle0, double rate0, double target, double max_rate,
                         double max_accel) {
  PlannedProfile p;
  const double d = target - angle0;
  if (d == 0.0 && rate0 == 0.0) {
    push(p, t0, target, 0.0, 0.0);
    p.end_s = t0;
    return p;
  }
  const double a = max_accel;
  // Signed displacement needed to stop from rate0; travel in the direction
  // that remains after stopping (rate0's direction when exactly enough).
  const double d_stop = rate0 * std::fabs(rate0) / (2.0 * a);
  const double rest = d - d_stop;
  const double s = rest > 0.0 ? 1.0 : rest < 0.0 ? -1.0 : (rate0 >= 0.0 ? 1.0 : -1.0);
  const double u = s * rate0;  // rate along the direction of travel (may be < 0)
  const double D = s * d;      // distance along it
  const double v_peak = std::min(max_rate, std::sqrt(std::max(0.0, (2.0 * a * D + u * u) / 2.0)));
  const double acc1 = v_peak >= u ? a : -a;
  const double d1 = (v_peak * v_peak - u * u) / (2.0 * acc1);
  const double d3 = v_peak * v_peak / (2.0 * a);
  // Cruise only when the rate limit caps the peak (else d2 is 0 up to rounding).
  const double d2 = v_peak < max_rate ? 0.0 : std::max(0.0, D - d1 - d3);
  const double T1 = std::fabs(v_peak - u) / a;
  const double T2 = v_peak > 0.0 ? d2 / v_peak : 0.0;
  const double T3 = v_peak / a;
  if (T1 > 0.0) push(p, t0, angle0, rate0, s * acc1);
  if (T2 > 0.0) push(p, t0 + T1, angle0 + s * d1, s * v_peak, 0.0);
  if (T3 > 0.0) push(p, t0 + T1 + T2, angle0 + s * (d1 + d2), s * v_peak, -s * a);
  p.end_s = t0 + T1 + T2 + T3;
  push(p, p.end_s, target, 0.0, 0.0);
  return p;
}

PlannedProfile plan_rate(double t0, double angle0, double rate0, double rate, double max_accel) {
  PlannedProfile p;
  const double T = std::fabs(rate - rate0) / max_accel;
  if (T > 0.0) {
    const double acc = rate > rate0 ? max_accel : -max_accel;
    push(p, t0, angle0, rate0, acc);
    push(p, t0 + T, angle0 + T * (rate0 + 0.5 * acc * T), rate, 0.0);
  } else {
    push(p, t0, angle0, rate, 0.0);
  }
  p.end_s = t0 + T;
  return p;
}

PlannedProfile plan_stop(double t0, double angle0, double rate0, double max_accel) {
  return plan_rate(t0, angle0, rate0, 0.0, max_accel);
}

void AxisTimeline::reset(double t0, double angle, double offset) {
  segs_.clear();
  segs_.push_back(MotionSegment{t0, angle, 0.0, 0.0, offset, 0.0});
}

void AxisTimeline::replace_from(double t, const PlannedProfile& p) {
  while (segs_.size() > 1 && segs_.back().t0_s >= t) segs_.pop_back();
  if (segs_.size() == 1 && segs_.back().t0_s >= t) segs_.clear();
  for (int i = 0; i < p.count; ++i) segs_.push_back(p.seg[i]);
}

}  // namespace rig
