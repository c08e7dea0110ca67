// The Kalman estimator (calib/README.md "Kalman estimator"): feedback
// iterations of kalman_pass() — compensate the samples with the estimate,
// run the filter over all samples, add its final dk — until every update is
// below `tolerance_sigma` of its sigma. Reports the rank, condition and
// null-space terms of the information the run carries about the terms.
// Over a term set beyond the core the feedback compensates a copy of the
// samples as a stream (compensate_samples, as the slope method does).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "rig/base/imu_errors.h"
#include "rig/base/term_set.h"
#include "rig/calib/kalman_filter.h"
#include "rig/calib/noise_model.h"

namespace rig {

struct KalmanSolveOptions {
  KalmanPassOptions pass;
  int max_iterations = 8;
  double tolerance_sigma = 0.05;
  ImuErrors initial;  ///< starting estimate of the core (the other terms start at zero)
  /// The terms estimated: any set (core, Ka2, lever, tGA, gsens).
  TermSet terms;
  /// Terms pinned to a known value (`--fix`): compensated, not estimated,
  /// written with sigma 0 and left out of the covariance.
  std::vector<FixedTerm> fixed;
  /// First pass's prior (SI), for the terms in `terms` (the others ignored).
  TermVec prior_sigma = kalman_default_prior_sigma(TermSet::all());
  /// Later passes centre the prior on the last estimate with this many of
  /// its sigma (capped by prior_sigma): the data dominate it ~1e4-fold.
  double later_prior_sigmas = 100.0;
  /// White-noise densities; zero (the default): estimated from the dwells'
  /// scatter (estimate_noise_densities), floored for noise-free data.
  NoiseDensities q;
  int threads = 0;  ///< for the noise estimate's step observations
  /// Called after each pass: (iteration, largest |update|/sigma).
  std::function<void(int, double)> progress;
};

/// Rank, condition and null space of the information about the terms.
struct Observability {
  int rank = 0;
  double condition = 0;           ///< of the column-normalised information (as for Phi)
  std::vector<int> unobservable;  ///< terms in the null space
};

/// From a posterior covariance P and the diagonal prior it started from
/// (sigma, SI; the terms with zero prior are not in the state and not
/// judged): information = P^-1 - prior^-1. A direction the data shrink by
/// less than tenfold from the prior counts as unobservable; `rank` counts
/// over the terms in the state, `unobservable` holds TermVec indices.
Observability observability_of(const TermMat& P, const TermVec& prior_sigma);

struct KalmanResult {
  ImuErrors estimate;                    ///< SI (the core part of estimate_all)
  ParamVec sigma;                        ///< predicted 1-sigma, SI
  ParamMat covariance;                   ///< SI, core block
  TermSet terms;                         ///< the set solved for
  ExtendedErrors estimate_all;           ///< every term, SI
  TermVec sigma_all = TermVec::Zero();   ///< predicted 1-sigma of each term, SI
  std::vector<int> estimated;            ///< TermVec indices estimated, ascending
  Eigen::MatrixXd covariance_estimated;  ///< SI, over `estimated`
  int iterations = 0;
  bool converged = false;
  std::vector<double> update_over_sigma;  ///< per pass, max |dk_i| / sigma_i
  Observability observability;
  /// sqrt of the mean normalised innovation squared of the last pass: ~1
  /// when the noise model explains the innovations; sigma is scaled by it
  /// when above 1.
  double noise_model_factor = 0;
  int updates = 0;  ///< zero-velocity updates per pass
  NoiseDensities q;
  std::vector<KalmanStepNis> steps;  ///< of the last pass
};

/// Throws InputError naming the terms the run leaves unobservable, the
/// step where the filter diverged.
KalmanResult solve_kalman(const Run& run, const KalmanSolveOptions& opt = {});

/// Diagnostics for calibration.json's extra keys (method "kalman").
std::string kalman_summary_json(const KalmanResult& r);

/// Calibration record: method "kalman", every term of the set, sigma and
/// the covariance of the estimated terms (as systematic_calibration).
Calibration kalman_calibration(const KalmanResult& r);

}  // namespace rig
