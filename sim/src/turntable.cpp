// Emulated three-axis turntable; see turntable.h.
#include "rig/sim/turntable.h"

#include <algorithm>
#include <cmath>

namespace rig::sim {

Turntable::Turntable(const TurntableConfig& cfg, uint64_t seed, double t0_s)
    : cfg_(cfg), now_s_(t0_s), rng_(seed) {
  for (int i = 0; i < kNumAxes; ++i) {
    AxisState& a = ax_[i];
    a.target_rad = cfg_.initial_angle_rad[i];
    a.motion_end_s = t0_s - cfg_.axes[i].settle_s;  // settled at rest from the start
    a.timeline.reset(t0_s, a.target_rad, draw_stop_error());
  }
}

void Turntable::advance_to(double t_s) {
  if (t_s < now_s_) return;
  now_s_ = t_s;
  for (auto& a : ax_)
    if (a.mode == AxisMode::rate && a.fault_code == kFaultNone && now_s_ >= a.limit_stop_s)
      a.fault_code = kFaultSoftLimit;
}

CommandStatus Turntable::command_position(int axis, double target, double rate, double accel) {
  AxisState& a = ax_[axis];
  const AxisLimits& lim = cfg_.axes[axis];
  if (!std::isfinite(target) || !std::isfinite(rate) || !std::isfinite(accel) || rate < 0 ||
      accel < 0)
    return CommandStatus::rejected_value;
  if (estopped_ || a.fault_code != kFaultNone) return CommandStatus::rejected_fault;
  if (lim.soft_limited && (target < lim.min_angle_rad || target > lim.max_angle_rad))
    return CommandStatus::rejected_limit;
  a.mode = AxisMode::position;
  a.target_rad = target;
  a.limit_stop_s = std::numeric_limits<double>::infinity();
  if (a.stuck) return CommandStatus::ok;
  const double vmax = rate > 0 ? std::min(rate, lim.max_rate_radps) : lim.max_rate_radps;
  const double amax = accel > 0 ? std::min(accel, lim.max_accel_radps2) : lim.max_accel_radps2;
  const MotionSegment& s = a.timeline.at(now_s_);
  const double e = s.offset(now_s_);
  PlannedProfile p =
      plan_move(now_s_, s.nominal_angle(now_s_), s.nominal_rate(now_s_), target, vmax, amax);
  if (p.end_s > now_s_) {
    // A real stop: a new stop error, reached linearly over the move.
    const double e_new = draw_stop_error();
    const double e_rate = (e_new - e) / (p.end_s - now_s_);
    for (int i = 0; i + 1 < p.count; ++i) {
      p.seg[i].offset0_rad = e + e_rate * (p.seg[i].t0_s - now_s_);
      p.seg[i].offset_rate_radps = e_rate;
    }
    p.seg[p.count - 1].offset0_rad = e_new;
    a.motion_end_s = p.end_s;
  } else {
    p.seg[p.count - 1].offset0_rad = e;  // already there: nothing moves
    a.motion_end_s = std::min(a.motion_end_s, now_s_);
  }
  a.timeline.replace_from(now_s_, p);
  return CommandStatus::ok;
}

CommandStatus Turntable::command_rate(int axis, double rate, double accel) {
  AxisState& a = ax_[axis];
  const AxisLimits& lim = cfg_.axes[axis];
  if (!std::isfinite(rate) || !std::isfinite(accel) || accel < 0)
    return CommandStatus::rejected_value;
  if (estopped_ || a.fault_code != kFaultNone) return CommandStatus::rejected_fault;
  rate = std::clamp(rate, -lim.max_rate_radps, lim.max_rate_radps);
  const double amax = accel > 0 ? std::min(accel, lim.max_accel_radps2) : lim.max_accel_radps2;
  a.mode = AxisMode::rate;
  a.rate_cmd_radps = rate;
  a.limit_stop_s = std::numeric_limits<double>::infinity();
  if (a.stuck) return CommandStatus::ok;
  const MotionSegment& s = a.timeline.at(now_s_);
  const double e = s.offset(now_s_);
  PlannedProfile p;
  if (lim.soft_limited && rate != 0.0) {
    const double limit = rate > 0 ? lim.max_angle_rad : lim.min_angle_rad;
    p = plan_move(now_s_, s.nominal_angle(now_s_), s.nominal_rate(now_s_), limit, std::fabs(rate),
                  amax);
    a.limit_stop_s = p.end_s;
    a.motion_end_s = p.count > 1 ? p.seg[1].t0_s : p.end_s;
  } else {
    p = plan_rate(now_s_, s.nominal_angle(now_s_), s.nominal_rate(now_s_), rate, amax);
    a.motion_end_s = p.end_s;
  }
  for (int i = 0; i < p.count; ++i) p.seg[i].offset0_rad = e;  // no stop: offset frozen
  a.timeline.replace_from(now_s_, p);
  advance_to(now_s_);
  return CommandStatus::ok;
}

void Turntable::brake(int axis) {
  AxisState& a = ax_[axis];
  if (a.stuck) return;
  const MotionSegment& s = a.timeline.at(now_s_);
  const double e = s.offset(now_s_);
  PlannedProfile p = plan_stop(now_s_, s.nominal_angle(now_s_), s.nominal_rate(now_s_),
                               cfg_.axes[axis].max_accel_radps2);
  for (int i = 0; i < p.count; ++i) p.seg[i].offset0_rad = e;
  a.timeline.replace_from(now_s_, p);
  a.motion_end_s = p.end_s;
  a.limit_stop_s = std::numeric_limits<double>::infinity();
}

void Turntable::command_off(int axis) {
  brake(axis);
  ax_[axis].mode = AxisMode::off;
}

void Turntable::inject_fault(int axis, int code) {
  brake(axis);
  ax_[axis].fault_code = code == kFaultNone ? 1 : code;
}

void Turntable::clear_fault(int axis) {
  if (estopped_) return;
  AxisState& a = ax_[axis];
  if (a.fault_code == kFaultNone) return;
  a.fault_code = kFaultNone;
  a.mode = AxisMode::off;
}

void Turntable::stick(int axis) {
  AxisState& a = ax_[axis];
  const MotionSegment& s = a.timeline.at(now_s_);
  PlannedProfile p;
  p.count = 1;
  p.seg[0] = MotionSegment{now_s_, s.nominal_angle(now_s_), 0.0, 0.0, s.offset(now_s_), 0.0};
  p.end_s = now_s_;
  a.timeline.replace_from(now_s_, p);
  a.motion_end_s = now_s_;
  a.stuck = true;
}

void Turntable::unstick(int axis) {
  ax_[axis].stuck = false;
}

void Turntable::estop() {
  for (int i = 0; i < kNumAxes; ++i) {
    brake(i);
    ax_[i].mode = AxisMode::off;
    ax_[i].fault_code = kFaultEstop;
  }
  estopped_ = true;
}

void Turntable::reset_estop() {
  estopped_ = false;
  for (auto& a : ax_)
    if (a.fault_code == kFaultEstop) a.fault_code = kFaultNone;
}

double Turntable::quantise(double x) const {
  const double lsb = cfg_.encoder_lsb_rad;
  double q = lsb > 0 ? lsb * std::round(x / lsb) : x;
  if (cfg_.wrap_reported) {
    q = std::fmod(q, 2.0 * kPi);
    if (q < 0) q += 2.0 * kPi;
    if (q >= 2.0 * kPi) q = 0.0;
  }
  return q;
}

AxisStatus Turntable::status(int axis) const {
  const AxisState& a = ax_[axis];
  const AxisLimits& lim = cfg_.axes[axis];
  const MotionSegment& s = a.timeline.at(now_s_);
  AxisStatus st;
  st.mode = a.mode;
  const double nominal = s.nominal_angle(now_s_);
  st.reported_rad = quantise(nominal);
  st.target_rad = a.target_rad;
  st.rate_cmd_radps = a.rate_cmd_radps;
  st.fault_code = a.fault_code;
  st.fault = a.fault_code != kFaultNone;
  st.stuck = a.stuck;
  st.moving = !s.is_static();
  const double lsb = cfg_.encoder_lsb_rad;
  const double q_nominal = lsb > 0 ? lsb * std::round(nominal / lsb) : nominal;
  st.in_position = a.mode == AxisMode::position && !a.stuck && !st.fault && !st.moving &&
                   now_s_ >= a.motion_end_s + lim.settle_s &&
                   std::fabs(q_nominal - a.target_rad) <= lim.in_position_window_rad;
  st.at_rate = a.mode == AxisMode::rate && !a.stuck && !st.fault && now_s_ >= a.motion_end_s;
  return st;
}

double Turntable::in_position_time(int axis) const {
  const AxisState& a = ax_[axis];
  if (a.mode != AxisMode::position || a.stuck || a.fault_code != kFaultNone || estopped_)
    return std::numeric_limits<double>::infinity();
  return std::max(now_s_, a.motion_end_s + cfg_.axes[axis].settle_s);
}

Vec3 Turntable::reported_angles(double t) const {
  Vec3 r;
  for (int i = 0; i < kNumAxes; ++i) r[i] = quantise(ax_[i].timeline.at(t).nominal_angle(t));
  return r;
}

Vec3 Turntable::true_angles(double t) const {
  Vec3 r;
  for (int i = 0; i < kNumAxes; ++i) r[i] = ax_[i].timeline.at(t).true_angle(t);
  return r;
}

Vec3 Turntable::true_rates(double t) const {
  Vec3 r;
  for (int i = 0; i < kNumAxes; ++i) r[i] = ax_[i].timeline.at(t).true_rate(t);
  return r;
}

Mat3 Turntable::C_bn(double t) const {
  const Vec3 a = true_angles(t);
  return table_C_bn(cfg_.geometry, cfg_.base_azimuth_rad, a[0], a[1], a[2]);
}

}  // namespace rig::sim
