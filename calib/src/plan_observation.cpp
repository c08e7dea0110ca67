// A plan's Phi from its nominal trajectory; see plan_observation.h.
#include "rig/calib/plan_observation.h"

#include "rig/calib/systematic_solver.h"

namespace rig {

Run nominal_run(const Plan& plan, const PlanTiming& timing, const NominalRig& rig) {
  const NominalTrajectory traj(plan, timing, rig);
  Run run;
  run.info = rig.info;
  run.steps = traj.steps();
  run.static_windows = traj.static_windows();
  // Samples ending at k / rate up to the end, on copies of the timelines
  // pruned as the samples pass (the breakpoint search stays short).
  std::array<AxisTimeline, base::kNumAxes> axes = traj.timelines();
  std::vector<double> cuts;
  const double rate = rig.info.imu_rate_hz;
  const double end_s = traj.end_s();
  run.imu.reserve(static_cast<size_t>(end_s * rate) + 2);
  int64_t k = 0;
  auto emit = [&] {
    const double t0 = static_cast<double>(k) / rate, t1 = static_cast<double>(k + 1) / rate;
    ImuSample smp{t1, Vec3::Zero(), Vec3::Zero()};
    NominalTrajectory::increments(rig, axes, t0, t1, smp.dtheta_b, smp.dv_b, cuts);
    run.imu.push_back(smp);
    ++k;
    for (auto& a : axes) a.prune_before(t1);
  };
  while (static_cast<double>(k + 1) / rate <= end_s) emit();
  if (static_cast<double>(run.imu.size()) / rate < end_s) emit();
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
