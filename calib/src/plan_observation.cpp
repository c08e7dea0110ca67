// A plan's Phi from its nominal trajectory; see plan_observation.h.
#include "rig/calib/plan_observation.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "rig/base/motion_profile.h"
#include "rig/calib/systematic_solver.h"

namespace rig {
namespace {

double wrap_pi(double a) {
  return a - 2.0 * kPi * std::round(a / (2.0 * kPi));
}

/// The commanded motion of the three axes and the IMU samples it produces.
class NominalRecorder {
 public:
  NominalRecorder(const NominalRig& rig, const PlanTiming& timing)
      : rig_(rig), settle_s_(timing.settle_s), w_ie_n_(rig.info.site.w_ie_n()) {
    for (auto& a : axes_) {
      a.timeline.reset(0.0, 0.0, 0.0);
      a.motion_end_s = -settle_s_;
    }
  }

  double now() const { return now_s_; }
  double target(int axis) const { return axes_[axis].target_rad; }

  /// Moves `axis` to `target_rad` from now; rate and accel 0 = the axis' limits.
  void command(int axis, double target_rad, double rate_radps = 0, double accel_radps2 = 0) {
    Axis& a = axes_[axis];
    const NominalAxis& lim = rig_.axes[axis];
    const double vmax =
        rate_radps > 0 ? std::min(rate_radps, lim.max_rate_radps) : lim.max_rate_radps;
    const double amax =
        accel_radps2 > 0 ? std::min(accel_radps2, lim.max_accel_radps2) : lim.max_accel_radps2;
    a.target_rad = target_rad;
    const MotionSegment& s = a.timeline.at(now_s_);
    const PlannedProfile p =
        plan_move(now_s_, s.nominal_angle(now_s_), s.nominal_rate(now_s_), target_rad, vmax, amax);
    a.motion_end_s = p.end_s > now_s_ ? p.end_s : std::min(a.motion_end_s, now_s_);
    a.timeline.replace_from(now_s_, p);
  }

  /// When every axis is in position (at rest settle_s).
  double all_in_position() const {
    double t = now_s_;
    for (const Axis& a : axes_) t = std::max(t, a.motion_end_s + settle_s_);
    return t;
  }

  /// Emits every sample ending at or before t, then moves the clock to t.
  void advance(double t_s) {
    while (static_cast<double>(k_ + 1) / rig_.info.imu_rate_hz <= t_s) emit_sample();
    now_s_ = std::max(now_s_, t_s);
  }
  void emit_sample() {
    const double rate = rig_.info.imu_rate_hz;
    const double t0 = static_cast<double>(k_) / rate, t1 = static_cast<double>(k_ + 1) / rate;
    ImuSample smp{t1, Vec3::Zero(), Vec3::Zero()};
    increments(t0, t1, 1.0 / rate, smp.dtheta_b, smp.dv_b);
    imu_.push_back(smp);
    ++k_;
    for (auto& a : axes_) a.timeline.prune_before(t1);
  }
  std::vector<ImuSample>& imu() { return imu_; }

 private:
  struct Axis {
    AxisTimeline timeline;
    double target_rad = 0.0;
    double motion_end_s = 0.0;
  };

  /// w_ib_b (rad/s) and f_b (m/s^2) at time t.
  void rates_at(double t, Vec3& w_ib_b, Vec3& f_b) const {
    Vec3 angle, rate;
    for (int i = 0; i < base::kNumAxes; ++i) {
      const MotionSegment& s = axes_[i].timeline.at(t);
      angle[i] = s.true_angle(t);
      rate[i] = s.true_rate(t);
    }
    const Mat3 C_bn =
        table_C_bn(rig_.info.geometry, rig_.info.base_azimuth_rad, angle[0], angle[1], angle[2]);
    w_ib_b = w_nb_b(rig_.info.geometry, angle, rate) + C_bn.transpose() * w_ie_n_;
    f_b = rig_.info.site.gravity_mps2 * C_bn.row(2).transpose();
  }

  /// Integrals of w_ib_b and f_b over (t0, t1]: Simpson's rule on each
  /// piece between the profiles' breakpoints (the integrands are smooth
  /// there); at rest the constant rates times dt_s, the interval's exact
  /// length.
  void increments(double t0, double t1, double dt_s, Vec3& dtheta_b, Vec3& dv_b) {
    std::vector<double>& cuts = cuts_;
    cuts.assign({t0, t1});
    bool still = true;
    for (const Axis& a : axes_) {
      for (const MotionSegment& s : a.timeline.segments())
        if (s.t0_s > t0 && s.t0_s < t1) cuts.push_back(s.t0_s);
      still = still && a.timeline.at(0.5 * (t0 + t1)).is_static();
    }
    Vec3 w, f;
    if (still && cuts.size() == 2) {
      rates_at(0.5 * (t0 + t1), w, f);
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
      rates_at(a, wa, fa);
      rates_at(0.5 * (a + b), wm, fm);
      rates_at(b, wb, fb);
      dtheta_b += h / 6.0 * (wa + 4.0 * wm + wb);
      dv_b += h / 6.0 * (fa + 4.0 * fm + fb);
    }
  }

  const NominalRig& rig_;
  double settle_s_;
  Vec3 w_ie_n_;
  std::array<Axis, base::kNumAxes> axes_{};
  double now_s_ = 0.0;
  int64_t k_ = 0;
  std::vector<ImuSample> imu_;
  std::vector<double> cuts_;  ///< breakpoints of the current sample, re-used
};

}  // namespace

Run nominal_run(const Plan& plan, const PlanTiming& timing, const NominalRig& rig) {
  if (plan.step_count() == 0)
    throw InputError("plan \"" + plan.name + "\" has no rotations; give each position one");
  const TimedPlan timed = timed_plan(plan, timing);
  Run run;
  run.info = rig.info;
  NominalRecorder rec(rig, timed.timing);
  int step = 0;
  double end_s = 0.0;
  for (const TimedPosition& pos : timed.positions) {
    rec.advance(end_s);
    for (int a = 0; a < base::kNumAxes; ++a) {
      if (!pos.angle_rad[a]) continue;
      const double cur = rec.target(a);
      rec.command(
          a, rig.axes[a].soft_limited ? *pos.angle_rad[a] : cur + wrap_pi(*pos.angle_rad[a] - cur));
    }
    double t_ready = rec.all_in_position();
    rec.advance(t_ready);
    if (pos.static_s > 0) {
      run.static_windows.push_back({t_ready, t_ready + pos.static_s});
      t_ready += pos.static_s;
    }
    end_s = t_ready;
    if (pos.rotations.empty()) continue;
    double align_start = t_ready, t_cmd = t_ready + pos.align_s;
    for (const TimedRotation& r : pos.rotations) {
      if (r.rate_radps > rig.axes[r.axis].max_rate_radps * (1 + 1e-12))
        throw InputError("plan \"" + plan.name + "\" step " + std::to_string(step + 1) + ": rate " +
                         std::to_string(r.rate_radps / kDeg) + " deg/s exceeds the table's " +
                         std::to_string(rig.axes[r.axis].max_rate_radps / kDeg) +
                         " deg/s; lower it");
      rec.advance(t_cmd);
      rec.command(r.axis, rec.target(r.axis) + r.angle_rad, r.rate_radps, r.accel_radps2);
      const double rotate_end = rec.all_in_position();
      const double dwell_end = rotate_end + r.dwell_s;
      run.steps.push_back(StepWindow{++step, align_start, t_cmd, rotate_end, dwell_end});
      align_start = rotate_end;
      t_cmd = dwell_end;
    }
    end_s = t_cmd;
  }
  rec.advance(end_s);
  if (static_cast<double>(rec.imu().size()) / rig.info.imu_rate_hz < end_s) rec.emit_sample();
  run.imu = std::move(rec.imu());
  return run;
}

Eigen::MatrixXd plan_observation_matrix(const Plan& plan, const PlanTiming& timing,
                                        const NominalRig& rig, const StepOptions& opt) {
  const Run run = nominal_run(plan, timing, rig);
  const auto steps = observe_steps(run, Compensator(), opt);
  Eigen::MatrixXd Phi;
  Eigen::VectorXd Y2;
  stack_observations(steps, Phi, Y2);
  return Phi;
}

}  // namespace rig
