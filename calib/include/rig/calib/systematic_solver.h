// The systematic calibration (calib/README.md "Solver"): iterate
//   compensate with the estimate -> align -> navigate -> fit Y2 -> solve
// until the update is below `tolerance_sigma` of the predicted sigma.
// Phi and Cov(Y2) are recomputed only after a large update (a chord
// iteration otherwise: they depend on the estimate through ppm-level
// changes of the navigated trajectory), so a pass after the first small
// update costs a navigation and a fit, not the error-model propagation.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "rig/base/imu_errors.h"
#include "rig/calib/least_squares.h"
#include "rig/calib/noise_model.h"
#include "rig/calib/step_observation.h"

namespace rig {

struct SolveOptions {
  StepOptions step;
  int max_iterations = 8;
  /// Stop when every |update| < this * sigma (the estimate is then within
  /// about 1e-3 of this of the fixed point: each pass contracts the error
  /// ~1000-fold).
  double tolerance_sigma = 0.05;
  /// Recompute Phi and Cov(Y2) in the next pass when some |update| exceeds
  /// this many sigma, or when a chord pass shrank the update less than
  /// tenfold; 0: in every pass (Gauss-Newton).
  double relinearize_sigma = 10.0;
  int threads = 0;    ///< 0: one per core
  ImuErrors initial;  ///< starting estimate (zero by default)
  /// The terms estimated. Beyond the core the slope method observes Ka2
  /// and gsens (they act in the dwells); lever and tGA act only while the
  /// table turns and are refused unless every one of them is in `fixed`.
  TermSet terms;
  /// Terms pinned to a value (compensated, not estimated); any term.
  std::vector<FixedTerm> fixed;
  /// Weight the observations with the white-noise model's Cov(Y2)
  /// (generalised least squares); false: ordinary least squares scaled by
  /// the residual scatter.
  bool noise_model = true;
  /// Called after each iteration: (iteration, largest |update|/sigma).
  std::function<void(int, double)> progress;
};

struct SystematicResult {
  ImuErrors estimate;                    ///< SI (the core part of estimate_all)
  ParamVec sigma;                        ///< predicted 1-sigma, SI (0 for a fixed term)
  ParamMat covariance;                   ///< SI, core block (0 rows/columns for fixed terms)
  TermSet terms;                         ///< the set solved for
  ExtendedErrors estimate_all;           ///< every term, SI (fixed ones at their value)
  TermVec sigma_all = TermVec::Zero();   ///< predicted 1-sigma of each term, SI
  std::vector<int> estimated;            ///< TermVec indices estimated, ascending
  Eigen::MatrixXd covariance_estimated;  ///< SI, over `estimated`
  int iterations = 0;
  int linearizations = 0;  ///< passes that recomputed Phi and Cov(Y2)
  bool converged = false;
  std::vector<double> update_over_sigma;  ///< per iteration, max |dk_i| / sigma_i
  std::vector<StepObservation> steps;     ///< from the last iteration
  double residual_sigma_mps2 = 0;         ///< s: RMS of the Y2 residual per dof (m/s^2)
  int rank = 0;
  double condition = 0;  ///< of the column-normalised Phi
  /// sqrt of the whitened residual variance: ~1 when the white-noise model
  /// explains the scatter; sigma is inflated by it when above 1.
  double noise_model_factor = 0;
  NoiseDensities q;  ///< estimated white-noise densities
};

/// Runs the observation of every step of `run` with `comp`, in parallel.
std::vector<StepObservation> observe_steps(const Run& run, const Compensator& comp,
                                           const StepOptions& opt, int threads = 0);

/// Throws InputError naming the parameters left unobservable by the plan
/// (the null-space terms, with rank and condition), and the terms of the
/// set the slope method cannot observe (lever, tGA) unless fixed.
SystematicResult solve_systematic(const Run& run, const SolveOptions& opt = {});

/// Stacks the steps' Phi blocks (3N x 21) and Y2 (3N).
void stack_observations(const std::vector<StepObservation>& steps, Eigen::MatrixXd& Phi,
                        Eigen::VectorXd& Y2);
/// The same for the columns `terms` (TermVec indices, Phi then Phi_ext).
void stack_observations(const std::vector<StepObservation>& steps, const std::vector<int>& terms,
                        Eigen::MatrixXd& Phi, Eigen::VectorXd& Y2);

/// Calibration record of a result: method, core parameters and sigma, the
/// extended terms, `terms` and the covariance of the estimated terms.
Calibration systematic_calibration(const SystematicResult& r, const std::string& method);
/// The same from its parts (shared by the estimators over a term set).
Calibration term_set_calibration(const std::string& method, const TermSet& terms,
                                 const ExtendedErrors& estimate_all, const TermVec& sigma_all,
                                 const std::vector<int>& estimated,
                                 const Eigen::MatrixXd& covariance_estimated);

/// The solve's diagnostics as a JSON object text for calibration.json's
/// extra keys: iterations, converged, rank, condition, residual, noise model,
/// and each step's fit. Shared by `rigcal solve` and rigd.
std::string systematic_summary_json(const SystematicResult& r);

/// Parameter names as strings (for messages).
std::vector<std::string> param_names();
/// The names of all kNumTerms terms as strings (for messages).
std::vector<std::string> term_names();

}  // namespace rig
