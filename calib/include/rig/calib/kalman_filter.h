// One pass of the error-state Kalman filter over all samples of a run
// (calib/README.md "Kalman estimator"). The IMU sits at the intersection of
// the table axes, so its velocity is zero during rotations and dwells alike:
// the navigated velocity is the velocity error, observed every block.
//
// State (46): x = [phi_n (3); dv_n (3); dk (40, rig/base/term_set.h)], with
// the computed C_bn = (I - [phi x]) C_bn_true, dv_n = v_computed - v_true
// and dk = k_true - k_compensated; a term with zero prior sigma is left out
// (its column of B is zeroed, so it never couples). With the core alone the
// pass runs with 21 parameter states (the 27-state filter, bit for bit as
// before the term sets), with core+Ka2 with 24 (the first 24 terms), else
// with all 40 (fixed sizes either way). Over a block of d seconds (mean rate w_b,
// mean specific force f_b, attitude C0 at its start and C1 at its end, C =
// (C0 + C1) / 2, F = [C f_b x], W = [w_ie_n x]):
//   phi' = (I - d W) phi - d C Jg dk + w_phi
//   dv'  = (I - 2 d W) dv + d F (I - d W / 2) phi
//          + (d C Ja - d^2 F C' Jg' / 2) dk + w_v
// (the recursion of step_observation.cpp), with J = term_jacobian(w_b,
// wdot_b, f_b, fdot_b) at the block means (exact for the terms linear in w
// and f; Ka2's f_i^2 gets the block's variance of f_i, (d fdot_i)^2 / 12;
// the lever arms' [w x]^2 at the mean rate differs from its block mean by
// the square of the rate's change in the block) and
// C' = (2 C0 + C1) / 3 (and J' the gyro rows with the force there, f_b -
// d fdot_b / 6, for the g-sensitivity): the attitude error from a gyro error grows
// linearly over the block, so its velocity effect weights the block's start
// twice (d^2/2 C(d/3) to first order in the turn; the mid-block C there is
// off by 1 % of the term for a 3.5-deg turn per block),
// and white noise Cov(w_phi) = d C diag(q_g) C^T, Cov(w_v) = d C diag(q_a) C^T.
// Attitude and velocity are fed back into the navigator after every update
// (closed loop); dk is not (the samples keep one compensation for the pass,
// so the pass's final dk is the estimate from all samples: a smoother adds
// nothing for constant states).
// The derivatives in J: the IMU sits at the table centre, so its specific
// force is constant in the navigation frame and fdot_b = -(w_b - C^T w_ie_n)
// x f_b (block means, no differencing of noisy samples); wdot_b is the
// change of the rate of the block's last sample interval from that of the
// previous block's last one, over the block (the sum over blocks telescopes
// to the whole change of rate).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "rig/base/imu_errors.h"
#include "rig/base/term_set.h"
#include "rig/calib/noise_model.h"
#include "rig/proto/run_format.h"

namespace rig {

inline constexpr int kKalmanNavStates = 6;
inline constexpr int kKalmanStates = kKalmanNavStates + kNumTerms;
using TermMat = Eigen::Matrix<double, kNumTerms, kNumTerms>;

struct KalmanPassOptions {
  double block_s = 0.1;  ///< period of the covariance propagation and of the observation (s)
  /// ... in the steps' alignment and dwell windows, where the table rests
  /// (s); a block there ends at the window's edge.
  double static_block_s = 1.0;
  /// A block also ends when the IMU has turned this far in it (rad): the
  /// block model is checked to 1e-3 for turns up to 2 deg (test).
  double max_block_turn_rad = 2.0 * kDeg;
  /// 1-sigma of the zero-velocity observation (m/s): the navigator's own
  /// integration error and the increments' quantisation.
  double velocity_sigma_mps = 1e-6;
  /// Prior 1-sigma of the initial attitude error: level (rad), heading (rad).
  double level_sigma_rad = 3e-3;
  double heading_sigma_rad = 0.1;
  /// The innovation test: the normalised innovation squared (per degree of
  /// freedom, ~1 for a consistent filter) averaged over `nis_window`
  /// consecutive updates above this means divergence (for white noise the
  /// mean of chi-square with 30 dof over 30 is above 25 with probability
  /// far below 1e-100).
  double max_window_nis = 25.0;
  int nis_window = 10;
  /// ... and the window's RMS innovation per axis is above this (m/s):
  /// on noise-free data the predicted size is the floor, and a navigator's
  /// or generator's rounding of a few um/s is no divergence.
  double min_divergent_innovation_mps = 1e-5;
  bool coning = true, sculling = true;
  /// false: skip the innovation test.
  bool innovation_test = true;
};

/// Where the innovation test first fired in a pass (KalmanPass::divergence).
struct KalmanDivergence {
  int step = 0;      ///< steps.csv step of the update
  double t_s = 0;    ///< sensor time of the update
  double ratio = 0;  ///< RMS innovation over the window / its predicted size
  std::string what;  ///< the refusal message, naming the step and the time
};

struct KalmanStepNis {
  int step = 0;
  double mean_nis = 0;  ///< per degree of freedom
  int updates = 0;
};

struct KalmanPass {
  TermVec dk = TermVec::Zero();  ///< final estimate of k_true - k_compensated (SI)
  TermMat P = TermMat::Zero();   ///< its covariance (SI; zero for terms left out)
  int updates = 0;
  double mean_nis = 0;  ///< over all updates, per degree of freedom
  std::vector<KalmanStepNis> steps;
  /// Set when the innovation test fired (the first window that did); the
  /// pass still runs to the end. solve_kalman judges its converged pass.
  std::optional<KalmanDivergence> divergence;
};

/// Runs the filter from the first step's alignment start to the last step's
/// dwell end on samples compensated by `comp`, with the parameters' prior
/// 1-sigma `prior_sigma` (SI, around the compensated values; 0 leaves the
/// term out of the state) and white-noise densities `q`. Records in `divergence` where the
/// innovations first exceed the innovation test's limit; throws InputError naming the step where
/// they turn non-finite.
KalmanPass kalman_pass(const Run& run, const Compensator& comp, const NoiseDensities& q,
                       const TermVec& prior_sigma, const KalmanPassOptions& opt = {});

/// The state transition of one block (A: nav 6x6, B: nav from dk 6x40) as
/// documented above; exposed for the tests' numerical check. wdot_b and
/// fdot_b (block means) act only on the lever-arm and tGA columns.
struct KalmanBlockModel {
  Eigen::Matrix<double, 6, 6> A;
  Eigen::Matrix<double, 6, kNumTerms> B;
};
KalmanBlockModel kalman_block_model(const Mat3& C_start, const Mat3& C_end, const Vec3& w_b,
                                    const Vec3& f_b, const Vec3& w_ie_n, double d_s,
                                    const Vec3& wdot_b = Vec3::Zero(),
                                    const Vec3& fdot_b = Vec3::Zero());

/// A prior wide enough for any navigation- or tactical-grade IMU: 1000 ppm,
/// 1000 arcsec, 10 mg, 10 deg/h; beyond the core 1000 ug/g^2, 100 mm,
/// 10 ms, 100 deg/h/g. Zero (left out) for the terms outside `terms`.
TermVec kalman_default_prior_sigma(const TermSet& terms = TermSet::core());

}  // namespace rig
