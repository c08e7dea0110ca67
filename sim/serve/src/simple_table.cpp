#include <algorithm>
#include <cmath>

#include "rig/calib/units.h"
#include "rig/proto/modbus_map.h"
#include "rig/sim/serve/table_backend.h"

namespace rig::sim::serve {

namespace mb = proto::mb;

namespace {
constexpr double kStepS = 1e-3;
constexpr double kRestRate = 1e-4 * kDeg;       // "moving" threshold (rad/s)
constexpr double kInPosition = 0.36 * kArcsec;  // (rad)
constexpr double kAtRate = 1e-3 * kDeg;         // (rad/s)
}  // namespace

SimpleTable::SimpleTable() {
  for (auto& a : ax_) {
    a.max_rate = 20.0 * kDeg;
    a.max_accel = 10.0 * kDeg;
  }
}

Refusal SimpleTable::permitted(int axis) const {
  if (axis < 0 || axis > 2) return Refusal::bad_value;
  if (estop_ || !interlock_ || ax_[axis].fault) return Refusal::not_permitted;
  return Refusal::none;
}

Refusal SimpleTable::command_position(int axis, double target_rad, double speed_rad_s) {
  if (!std::isfinite(target_rad) || !std::isfinite(speed_rad_s)) return Refusal::bad_value;
  if (auto r = permitted(axis); r != Refusal::none) return r;
  Ax& a = ax_[axis];
  a.mode = mb::kModePosition;
  a.target = target_rad;
  a.speed = std::min(std::fabs(speed_rad_s) > 0 ? std::fabs(speed_rad_s) : a.max_rate, a.max_rate);
  return Refusal::none;
}

Refusal SimpleTable::command_rate(int axis, double rate_rad_s) {
  if (!std::isfinite(rate_rad_s)) return Refusal::bad_value;
  if (auto r = permitted(axis); r != Refusal::none) return r;
  Ax& a = ax_[axis];
  if (std::fabs(rate_rad_s) > a.max_rate * (1 + 1e-6)) return Refusal::bad_value;
  a.mode = mb::kModeRate;
  a.rate_cmd = rate_rad_s;
  return Refusal::none;
}

void SimpleTable::command_off(int axis) {
  if (axis >= 0 && axis < 3) ax_[axis].mode = mb::kModeOff;
}

Refusal SimpleTable::set_limits(int axis, double max_rate, double max_accel) {
  if (axis < 0 || axis > 2 || !(max_rate > 0) || !(max_accel > 0) || !std::isfinite(max_rate) ||
      !std::isfinite(max_accel))
    return Refusal::bad_value;
  ax_[axis].max_rate = max_rate;
  ax_[axis].max_accel = max_accel;
  return Refusal::none;
}

void SimpleTable::stop_all(uint16_t fault_code) {
  for (auto& a : ax_) {
    a.mode = mb::kModeOff;
    if (fault_code) a.fault = fault_code;
  }
}

void SimpleTable::clear_faults() {
  for (auto& a : ax_) {
    if (a.fault == mb::kFaultEstop && estop_) continue;
    if (a.fault == mb::kFaultInterlock && !interlock_) continue;
    a.fault = 0;
  }
}

void SimpleTable::set_estop(bool asserted) {
  estop_ = asserted;
  if (asserted) stop_all(mb::kFaultEstop);
}
void SimpleTable::set_interlock(bool closed) {
  interlock_ = closed;
  if (!closed) stop_all(mb::kFaultInterlock);
}

void SimpleTable::advance_to(double t_s) {
  while (t_s_ + kStepS <= t_s) {
    step(kStepS);
    t_s_ += kStepS;
  }
  if (t_s > t_s_) {
    step(t_s - t_s_);
    t_s_ = t_s;
  }
}

void SimpleTable::step(double dt) {
  for (auto& a : ax_) {
    double want = 0;
    if (a.mode == mb::kModeRate) {
      want = a.rate_cmd;
    } else if (a.mode == mb::kModePosition) {
      const double err = a.target - a.angle;
      // Fastest rate that can still stop at the target.
      want = std::copysign(std::min(a.speed, std::sqrt(2.0 * a.max_accel * std::fabs(err))), err);
      if (std::fabs(err) < a.max_accel * dt * dt && std::fabs(a.rate) < a.max_accel * dt) {
        a.angle = a.target;
        a.rate = 0;
        continue;
      }
    }
    const double dv = std::clamp(want - a.rate, -a.max_accel * dt, a.max_accel * dt);
    const double r0 = a.rate;
    a.rate += dv;
    a.angle += 0.5 * (r0 + a.rate) * dt;
  }
}

AxisReading SimpleTable::axis(int axis) const {
  const Ax& a = ax_[axis];
  AxisReading r;
  r.mode = a.mode;
  r.angle_rad = a.angle;
  r.rate_rad_s = a.rate;
  r.fault_code = a.fault;
  uint16_t b = mb::kStHomed;
  const bool moving = std::fabs(a.rate) > kRestRate;
  if (moving) b |= mb::kStMoving;
  if (a.mode == mb::kModePosition && !moving && std::fabs(a.angle - a.target) < kInPosition)
    b |= mb::kStInPosition;
  if (a.mode == mb::kModeRate && std::fabs(a.rate - a.rate_cmd) < kAtRate) b |= mb::kStAtRate;
  if (a.fault) b |= mb::kStFault;
  r.status_bits = b;
  return r;
}

std::array<double, 3> SimpleTable::true_angles_rad() const {
  return {ax_[0].angle, ax_[1].angle, ax_[2].angle};
}

}  // namespace rig::sim::serve
