// The calibration at the end of a run: reads the recording, applies the
// quality checks of `rigcal solve` (calib/README.md "Quality checks") and,
// when they pass, writes calibration.json (the [calibration] method's, the
// other methods' and the separated solution beside it) and report.txt with
// figures. Runs on the sequencer's
// solver thread; touches only the run directory.
#pragma once

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rig/base/term_set.h"
#include "rig/proto/run_format.h"

namespace rig::daemon {

/// The end-of-run report's figures, drawn into `dir`/figures with gnuplot:
/// dwell_fits.png (each dwell's velocity error with its fit) and
/// table_angles.png. Returns the report's "figures:" lines, or a note
/// saying why none were drawn (gnuplot missing); never throws.
std::string report_figures(const Run& run, const std::filesystem::path& dir, const std::string& id);

/// What the end-of-run solve runs ([calibration] method / methods, terms).
struct RunSolveSettings {
  /// "systematic" (the slope method) and/or "kalman" (the Kalman estimator
  /// over all samples). The first writes calibration.json and is the one the
  /// quality checks judge; each other one goes into calibration.json under
  /// its method's name (as "separated" does), with "error" when it failed.
  std::vector<std::string> methods = {"systematic"};
  TermSet terms;  ///< the term set every method estimates
};

/// The keys it adds to outcome.json: "solve" = "done" | "rejected" (with
/// "solve_problems", nothing written but report.txt) | "failed" (with
/// "solve_error"), "imu_samples", "solve_s". `steps_planned` > the steps
/// recorded: the run was aborted, and parameters its steps leave
/// unobservable are put down to the abort, not to the plan.
/// "solve_method" and "solve_terms" say which estimator and term set wrote
/// calibration.json. `settings`: the estimators and the term set ([calibration]).
/// `before_html` runs after the calibration and report.txt are written and
/// before report.html, with the result so far: the place for files the
/// HTML report shows (acceptance.json, the record) and keys it adds to the result.
/// `records_url`: the records database whose calibrations of the unit
/// report.html's history shows ("" = none asked; a failing one is noted there).
nlohmann::json solve_run_directory(
    const std::filesystem::path& dir, const std::string& id, int steps_planned = 0,
    const RunSolveSettings& settings = {},
    const std::function<void(nlohmann::json& result, const Run& run)>& before_html = {},
    const std::string& records_url = "");

/// The runs under `storage_dir` whose end-of-run solve was cut short (rigd
/// was killed while solving: outcome.json still says "pending") get
/// "solve": "failed" with a "solve_error" naming `rigcal solve` for the
/// directory. Call at start-up, before a run starts; returns their ids.
std::vector<std::string> settle_interrupted_solves(const std::filesystem::path& storage_dir);

}  // namespace rig::daemon
