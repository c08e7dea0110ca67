// A plan's nominal trajectory; see nominal_trajectory.h.
#include "rig/calib/nominal_trajectory.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace rig {
namespace {

double wrap_pi(double a) {
  return a - 2.0 * kPi * std::round(a / (2.0 * kPi));
}

void state_of(const NominalRig& rig, const std::array<AxisTimeline, base::kNumAxes>& axes, double t,
              Mat3& C_bn, Vec3& w_ib_b, Vec3& f_b) {
  Vec3 angle, rate;
  for (int i = 0; i < base::kNumAxes; ++i) {
    const MotionSegment& s = axes[i].at(t);
    angle[i] = s.true_angle(t);
    rate[i] = s.true_rate(t);
  }
  C_bn = table_C_bn(rig.info.geometry, rig.info.base_azimuth_rad, angle[0], angle[1], angle[2]);
  w_ib_b = w_nb_b(rig.info.geometry, angle, rate) + C_bn.transpose() * rig.info.site.w_ie_n();
  f_b = rig.info.site.gravity_mps2 * C_bn.row(2).transpose();
}

}  // namespace

NominalTrajectory::NominalTrajectory(const Plan& plan, const PlanTiming& timing,
                                     const NominalRig& rig)
    : rig_(rig) {
  if (plan.step_count() == 0)
    throw InputError("plan \"" + plan.name + "\" has no rotations; give each position one");
  const TimedPlan timed = timed_plan(plan, timing);
  const double settle_s = timed.timing.settle_s;
  std::array<double, base::kNumAxes> target{}, motion_end{};
  for (int a = 0; a < base::kNumAxes; ++a) {
    axes_[a].reset(0.0, 0.0, 0.0);
    motion_end[a] = -settle_s;
  }
  double now = 0;
  // Moves `axis` to `target_rad` from now; rate and accel 0 = the axis' limits.
  auto command = [&](int axis, double target_rad, double rate_radps, double accel_radps2) {
    const NominalAxis& lim = rig_.axes[axis];
    const double vmax =
        rate_radps > 0 ? std::min(rate_radps, lim.max_rate_radps) : lim.max_rate_radps;
    const double amax =
        accel_radps2 > 0 ? std::min(accel_radps2, lim.max_accel_radps2) : lim.max_accel_radps2;
    target[axis] = target_rad;
    const MotionSegment& s = axes_[axis].at(now);
    const PlannedProfile p =
        plan_move(now, s.nominal_angle(now), s.nominal_rate(now), target_rad, vmax, amax);
    motion_end[axis] = p.end_s > now ? p.end_s : std::min(motion_end[axis], now);
    axes_[axis].replace_from(now, p);
  };
  auto all_in_position = [&] {
    double t = now;
    for (double e : motion_end) t = std::max(t, e + settle_s);
    return t;
  };
  int step = 0;
  double end_s = 0.0;
  for (const TimedPosition& pos : timed.positions) {
    now = std::max(now, end_s);
    for (int a = 0; a < base::kNumAxes; ++a) {
      if (!pos.angle_rad[a]) continue;
      command(a,
              rig_.axes[a].soft_limited ? *pos.angle_rad[a]
                                        : target[a] + wrap_pi(*pos.angle_rad[a] - target[a]),
              0, 0);
    }
    double t_ready = all_in_position();
    now = std::max(now, t_ready);
    if (pos.static_s > 0) {
      static_windows_.push_back({t_ready, t_ready + pos.static_s});
      t_ready += pos.static_s;
    }
    end_s = t_ready;
    if (pos.rotations.empty()) continue;
    double align_start = t_ready, t_cmd = t_ready + pos.align_s;
    for (const TimedRotation& r : pos.rotations) {
      if (r.rate_radps > rig_.axes[r.axis].max_rate_radps * (1 + 1e-12))
        throw InputError("plan \"" + plan.name + "\" step " + std::to_string(step + 1) + ": rate " +
                         std::to_string(r.rate_radps / kDeg) + " deg/s exceeds the table's " +
                         std::to_string(rig_.axes[r.axis].max_rate_radps / kDeg) +
                         " deg/s; lower it");
      now = std::max(now, t_cmd);
      command(r.axis, target[r.axis] + r.angle_rad, r.rate_radps, r.accel_radps2);
      const double rotate_end = all_in_position();
      const double dwell_end = rotate_end + r.dwell_s;
      steps_.push_back(StepWindow{++step, align_start, t_cmd, rotate_end, dwell_end});
      align_start = rotate_end;
      t_cmd = dwell_end;
    }
    end_s = t_cmd;
  }
  end_s_ = end_s;
}

void NominalTrajectory::state_at(double t_s, Mat3& C_bn, Vec3& w_ib_b, Vec3& f_b) const {
  state_of(rig_, axes_, t_s, C_bn, w_ib_b, f_b);
}

Vec3 NominalTrajectory::angles_at(double t_s) const {
  Vec3 angle;
  for (int i = 0; i < base::kNumAxes; ++i) angle[i] = axes_[i].at(t_s).true_angle(t_s);
  return angle;
}

std::vector<double> NominalTrajectory::breakpoints(double t0_s, double t1_s) const {
  std::vector<double> cuts;
  for (const AxisTimeline& a : axes_)
    for (const MotionSegment& s : a.segments())
      if (s.t0_s > t0_s && s.t0_s < t1_s) cuts.push_back(s.t0_s);
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
  return cuts;
}

void NominalTrajectory::increments(double t0_s, double t1_s, Vec3& dtheta_b, Vec3& dv_b) const {
  std::vector<double> cuts;
  increments(rig_, axes_, t0_s, t1_s, dtheta_b, dv_b, cuts);
}

void NominalTrajectory::increments(const NominalRig& rig,
                                   const std::array<AxisTimeline, base::kNumAxes>& axes, double t0,
                                   double t1, Vec3& dtheta_b, Vec3& dv_b,
                                   std::vector<double>& cuts) {
  const double dt_s = t1 - t0;
  cuts.assign({t0, t1});
  bool still = true;
  for (const AxisTimeline& a : axes) {
    for (const MotionSegment& s : a.segments())
      if (s.t0_s > t0 && s.t0_s < t1) cuts.push_back(s.t0_s);
    still = still && a.at(0.5 * (t0 + t1)).is_static();
  }
  Vec3 w, f;
  Mat3 C;
  if (still && cuts.size() == 2) {
    state_of(rig, axes, 0.5 * (t0 + t1), C, w, f);
    dtheta_b = w * dt_s;
    dv_b = f * dt_s;
    return;
  }
  std::sort(cuts.begin(), cuts.end());
  dtheta_b.setZero();
  dv_b.setZero();
  for (size_t i = 0; i + 1 < cuts.size(); ++i) {
    const double a = cuts[i], b = cuts[i + 1], h = b - a;
    if (!(h > 0)) continue;
    // Angles and rates are continuous at the breakpoints (only the
    // acceleration jumps), so the ends may take either segment.
    Vec3 wa, fa, wm, fm, wb, fb;
    state_of(rig, axes, a, C, wa, fa);
    state_of(rig, axes, 0.5 * (a + b), C, wm, fm);
    state_of(rig, axes, b, C, wb, fb);
    dtheta_b += h / 6.0 * (wa + 4.0 * wm + wb);
    dv_b += h / 6.0 * (fa + 4.0 * fm + fb);
  }
}

}  // namespace rig
