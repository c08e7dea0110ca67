// Fast predicted covariance of a plan from its nominal trajectory alone, no
// samples (calib/README.md "Predicted covariance of a plan"):
//  - the slope method (systematic_solver.h): the covariance it reports,
//    (Phi^T R^-1 Phi)^-1 with the noise-model factor at 1, where each step's
//    Phi block and noise influences come from the same linear error model as
//    observe_step, in closed form over the alignment window and the dwell
//    (constant attitude: series in the Earth rate, the dwell fit's slope
//    functional applied analytically) and in blocks of <= 0.5 deg over the
//    rotation; Cov(Y2) by y2_noise_covariance, the solver's own;
//  - the Kalman estimator (kalman_filter.h): the covariance of its filter
//    along the trajectory, blocks of kalman_block_model() of <= 1 deg and
//    2 s in motion and 10 s at rest, minus the prior's information (the
//    Cramer-Rao bound, as cramer_rao_bound computes it from all samples).
// Both run in a few milliseconds for a 16-step plan (tests/bench).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "rig/base/term_set.h"
#include "rig/calib/kalman_filter.h"
#include "rig/calib/noise_model.h"
#include "rig/calib/nominal_trajectory.h"
#include "rig/calib/step_observation.h"

namespace rig {

enum class PlanMethod { systematic, kalman };

struct PlanCovarianceOptions {
  TermSet terms;  ///< the set estimated (slope: core, Ka2, gsens; Kalman: the same)
  /// Slope method: rotation blocks turn at most this far (rad) and last at
  /// most rotation_block_s.
  double rotation_block_turn_rad = 0.5 * kDeg;
  double rotation_block_s = 1.0;
  /// Kalman: blocks in motion turn at most this far (rad) and last at most
  /// kalman_motion_block_s; at rest they last kalman_static_block_s.
  double kalman_block_turn_rad = 1.0 * kDeg;
  /// ... with gsens in the set (the force changes in the gyro rows while
  /// the table turns: 1-deg blocks leave 2.5 % on the diagonal Gg terms at
  /// 5 deg/s, 0.5-deg ones 0.6 %).
  double kalman_block_turn_gsens_rad = 0.5 * kDeg;
  double kalman_motion_block_s = 2.0;
  /// In motion the zero-velocity update comes once the table has turned
  /// this far (rad) since the last one (the blocks between only
  /// propagate); at rest every block is updated, and with lever arms every
  /// block while the rate changes.
  double kalman_update_turn_rad = 4.0 * kDeg;
  double kalman_static_block_s = 10.0;
  KalmanPassOptions kalman;  ///< velocity sigma and the initial attitude prior
};

struct PlanCovariance {
  PlanMethod method = PlanMethod::systematic;
  TermSet terms;
  std::vector<int> estimated;       ///< TermVec indices, ascending
  Eigen::MatrixXd covariance;       ///< SI, over `estimated`
  TermVec sigma = TermVec::Zero();  ///< SI, 0 outside the set
  int rank = 0;
  double condition = 0;
  std::vector<int> unobservable;  ///< TermVec indices; empty when observable
  double duration_s = 0;          ///< plan duration: the last window's end (s)
  bool observable() const { return unobservable.empty() && rank == int(estimated.size()); }
};

/// Each step's Phi (core and Phi_ext) and noise influences in closed form,
/// as observe_step would give them on the nominal run (the other members
/// are left default). Throws InputError for a window under 5 s.
std::vector<StepObservation> nominal_step_observations(const NominalTrajectory& traj,
                                                       const PlanCovarianceOptions& opt = {});

/// The slope method's predicted covariance. Does not throw for an
/// unobservable plan: `unobservable` names the null space (then
/// `covariance` is of the pseudo-inverse). Throws InputError for a set the
/// slope method cannot estimate (lever, tGA) or a window under 5 s.
PlanCovariance predict_systematic(const NominalTrajectory& traj, const NoiseDensities& q,
                                  const PlanCovarianceOptions& opt = {});

/// The Kalman estimator's predicted covariance (Cramer-Rao bound of the
/// linearised model), for any term set (lever and tGA from the nominal
/// rates and angular accelerations of the turns).
PlanCovariance predict_kalman(const NominalTrajectory& traj, const NoiseDensities& q,
                              const PlanCovarianceOptions& opt = {});

/// Either, by method.
PlanCovariance predict_plan_covariance(PlanMethod method, const NominalTrajectory& traj,
                                       const NoiseDensities& q,
                                       const PlanCovarianceOptions& opt = {});

/// "systematic" / "kalman"; parse throws InputError naming the valid ones.
std::string plan_method_name(PlanMethod m);
PlanMethod parse_plan_method(const std::string& text);

}  // namespace rig
