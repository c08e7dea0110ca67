// A plan's nominal trajectory on an ideal rig (calib/README.md "A plan's Phi
// without a run"): each axis on its trapezoid (rig/base/motion_profile.h)
// exactly to its targets, the steps' and static windows timed as rigd and
// the emulator time them, and the body rate, specific force and attitude at
// any time in closed form. nominal_run() samples it; the fast predicted
// covariance (plan_covariance.h) integrates it in coarse blocks.
#pragma once

#include <array>
#include <vector>

#include "rig/base/motion_profile.h"
#include "rig/base/table_axes.h"
#include "rig/base/units.h"
#include "rig/proto/plan.h"
#include "rig/proto/run_format.h"

namespace rig {

/// One axis of the nominal table; the plan's timing gives the rotations'
/// rate and acceleration, these the position moves (and cap the rotations).
struct NominalAxis {
  double max_rate_radps = 20.0 * kDeg;    ///< (rad/s)
  double max_accel_radps2 = 10.0 * kDeg;  ///< (rad/s^2)
  bool soft_limited = false;              ///< false: slip rings, positions reached the short way
};

struct NominalRig {
  RunInfo info;  ///< site, geometry, base azimuth, IMU rate of the run
  std::array<NominalAxis, base::kNumAxes> axes{};
};

/// The commanded motion of a plan, whole (every axis' segments kept).
class NominalTrajectory {
 public:
  /// Throws InputError for a plan without rotations or a rotation faster
  /// than the table's limit (naming the step).
  NominalTrajectory(const Plan& plan, const PlanTiming& timing, const NominalRig& rig);

  const std::vector<StepWindow>& steps() const { return steps_; }
  const std::vector<StaticWindow>& static_windows() const { return static_windows_; }
  double end_s() const { return end_s_; }  ///< the last window's end (s)
  const NominalRig& rig() const { return rig_; }
  const std::array<AxisTimeline, base::kNumAxes>& timelines() const { return axes_; }

  /// Attitude (body to ENU), w_ib_b (rad/s) and f_b (m/s^2) at time t.
  void state_at(double t_s, Mat3& C_bn, Vec3& w_ib_b, Vec3& f_b) const;
  /// Axis angles (rad) at time t.
  Vec3 angles_at(double t_s) const;
  /// Exact integrals of w_ib_b and f_b over (t0, t1] (Simpson's rule between
  /// the profiles' breakpoints, where the integrands are smooth).
  void increments(double t0_s, double t1_s, Vec3& dtheta_b, Vec3& dv_b) const;
  /// Every segment start of every axis in (t0, t1), ascending.
  std::vector<double> breakpoints(double t0_s, double t1_s) const;

  /// The same from given timelines (nominal_run samples with pruned copies).
  static void increments(const NominalRig& rig,
                         const std::array<AxisTimeline, base::kNumAxes>& axes, double t0_s,
                         double t1_s, Vec3& dtheta_b, Vec3& dv_b, std::vector<double>& cuts);

 private:
  NominalRig rig_;
  std::array<AxisTimeline, base::kNumAxes> axes_{};
  std::vector<StepWindow> steps_;
  std::vector<StaticWindow> static_windows_;
  double end_s_ = 0;
};

}  // namespace rig
