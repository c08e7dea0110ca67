// A plan's observation matrix Phi from its nominal trajectory, without the
// emulator: the error-free, noise-free increments of the commanded motion
// (each axis on its trapezoid, rig/base/motion_profile.h, exactly at its
// targets) go through the solver's own step observation (observe_steps),
// so `rigcal plan` reports the observability the solver will see.
#pragma once

#include <Eigen/Core>
#include <array>

#include "rig/calib/nominal_trajectory.h"
#include "rig/calib/step_observation.h"
#include "rig/proto/plan.h"
#include "rig/proto/run_format.h"

namespace rig {

/// The plan run on an ideal rig: exact increments of the nominal trajectory
/// (samples ending at k / imu_rate_hz), the steps' windows and the static
/// windows, timed like rigd and the emulator run a plan (rig::timed_plan of
/// `plan` over `timing`: in position settle_s after an axis stops, the
/// position's static window, its align_s, each rotation's dwell_s).
/// Throws InputError for a plan without rotations.
Run nominal_run(const Plan& plan, const PlanTiming& timing, const NominalRig& rig);

/// Phi (3 rows per step x 21) of the nominal run, by observe_steps.
Eigen::MatrixXd plan_observation_matrix(const Plan& plan, const PlanTiming& timing,
                                        const NominalRig& rig, const StepOptions& opt = {});

}  // namespace rig
