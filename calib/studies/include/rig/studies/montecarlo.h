// Monte-Carlo study of the calibration: emulate a scenario with seeds
// seed, seed+1, ... in memory, solve each run by the systematic and the
// separated method, and collect the estimation errors against the
// scenario's truth. Runs go to `jobs` worker threads; each holds one run at
// a time, so memory grows with jobs, not with runs.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "rig/base/imu_errors.h"
#include "rig/base/term_set.h"
#include "rig/sim/record.h"
#include "rig/sim/scenario.h"

namespace rig::studies {

struct MonteCarloOptions {
  int runs = 100;
  int jobs = 0;            ///< worker threads; 0: one per core
  uint64_t seed = 1;       ///< run i is emulated with seed + i
  bool separated = true;   ///< also solve by the separated method
  bool kalman = false;     ///< also solve by the Kalman estimator (warm-started like systematic)
  int max_iterations = 8;  ///< systematic solver iterations
  /// Start the systematic iteration from the separated estimate (needs
  /// `separated`): it is already within a few sigma, so the solver
  /// converges in two navigation passes instead of four. The converged
  /// result does not depend on the start (update < tolerance * sigma).
  bool warm_start = true;
  /// Also solve each run by the slope method with each of these term sets
  /// that it observes (slope_term_sets: none with lever or tGA, which act
  /// only while the table turns), from the same warm start; with `kalman`
  /// also by the Kalman estimator with each of them.
  std::vector<TermSet> term_sets;
  /// Called after each finished run (from a worker, serialised): (done, total).
  std::function<void(int, int)> progress;
};

/// One run's outcome for one estimator over all terms (estimate - truth;
/// zero for terms outside the set).
struct TermSetOutcome {
  TermVec error = TermVec::Zero(), sigma = TermVec::Zero();
  bool converged = false;
  /// The estimator refused the run (InputError: the Kalman innovation
  /// test, an unobservable term); `refusal` says why; error and sigma stay 0.
  bool refused = false;
  std::string refusal;
};

/// One run's outcome; errors are estimate - truth (SI).
struct MonteCarloRun {
  std::vector<TermSetOutcome> term_sets;  ///< one per slope_term_sets(options)
  /// The Kalman estimator's, one per MonteCarloOptions::term_sets (when kalman).
  std::vector<TermSetOutcome> kalman_term_sets;
  int index = 0;
  uint64_t seed = 0;
  ParamVec sys_error = ParamVec::Zero(), sys_sigma = ParamVec::Zero();
  ParamVec sep_error = ParamVec::Zero(), sep_sigma = ParamVec::Zero();
  int sys_iterations = 0;
  bool sys_converged = false;
  double residual_sigma_mps2 = 0;  ///< systematic Y2 residual scatter (m/s^2)
  ParamVec kal_error = ParamVec::Zero(), kal_sigma = ParamVec::Zero();  ///< when opt.kalman
  int kal_iterations = 0;
  bool kal_converged = false;
  bool kal_refused = false;  ///< the Kalman estimator refused the run (kal_refusal says why)
  std::string kal_refusal;
};

/// Per-parameter statistics over the runs (SI).
struct ErrorStats {
  ParamVec mean = ParamVec::Zero();   ///< mean error
  ParamVec rms = ParamVec::Zero();    ///< root-mean-square error
  ParamVec sigma = ParamVec::Zero();  ///< mean predicted 1-sigma
  /// Runs the estimator refused (left out of the statistics above), the
  /// first one's reason and every one's seed (`rigsim record --seed`).
  int refused = 0;
  std::string refusal;
  std::vector<uint64_t> refused_seeds;
};

/// The same over all terms, for one term set.
struct TermSetStats {
  std::string method = "systematic";  ///< the estimator: "systematic" or "kalman"
  TermSet terms;
  TermVec mean = TermVec::Zero(), rms = TermVec::Zero(), sigma = TermVec::Zero();
  int not_converged = 0;
  int refused = 0;  ///< runs refused (left out of the statistics), first reason below
  std::string refusal;
  std::vector<uint64_t> refused_seeds, not_converged_seeds;  ///< to re-run them alone
};

struct MonteCarloResult {
  std::vector<MonteCarloRun> runs;  ///< in index order
  ErrorStats systematic, separated, kalman;
  std::vector<TermSetStats> term_sets;         ///< one per slope_term_sets(options)
  std::vector<TermSetStats> kalman_term_sets;  ///< one per MonteCarloOptions::term_sets
  double seconds = 0;                          ///< wall time
};

/// Emulates run `index` of the study with seed `seed` into `scratch` (its
/// vectors are cleared and refilled, keeping their capacity, so a worker
/// re-uses the same pages run after run) and solves it.
MonteCarloRun run_monte_carlo_case(const sim::Scenario& s, uint64_t seed, int index,
                                   const MonteCarloOptions& opt, sim::MemoryRunSink& scratch);

/// The sets of opt.term_sets the slope method observes (no lever, no tGA).
std::vector<TermSet> slope_term_sets(const MonteCarloOptions& opt);

/// Statistics of errors and sigmas; `separated` picks the method.
ErrorStats error_stats(const std::vector<MonteCarloRun>& runs, bool separated);
/// The same for any method's error and sigma members; with `refused`
/// (and `refusal`), refused runs are counted and left out.
ErrorStats error_stats(const std::vector<MonteCarloRun>& runs, ParamVec MonteCarloRun::*error,
                       ParamVec MonteCarloRun::*sigma, bool MonteCarloRun::*refused = nullptr,
                       std::string MonteCarloRun::*refusal = nullptr);

/// Statistics of term set k over the runs (refused runs counted and left
/// out), for the slope method's outcomes (k into slope_term_sets) or (`outcomes` =
/// &MonteCarloRun::kalman_term_sets, method "kalman") the Kalman estimator's.
TermSetStats term_set_stats(
    const std::vector<MonteCarloRun>& runs, size_t k, const TermSet& set,
    std::vector<TermSetOutcome> MonteCarloRun::*outcomes = &MonteCarloRun::term_sets,
    const std::string& method = "systematic");

/// The whole study, parallel over runs. Throws InputError for a bad
/// scenario (found on the first run).
MonteCarloResult run_monte_carlo(const sim::Scenario& s, const MonteCarloOptions& opt);

}  // namespace rig::studies
