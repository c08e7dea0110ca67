#include "rig/daemon/run_solve.h"

#include <chrono>
#include <cstdio>
#include <fstream>

#include "rig/calib/figures.h"
#include "rig/calib/kalman_solver.h"
#include "rig/calib/report.h"
#include "rig/calib/report_html.h"
#include "rig/calib/run_figures.h"
#include "rig/calib/run_quality.h"
#include "rig/calib/separated_solver.h"
#include "rig/calib/systematic_solver.h"
#include "rig/daemon/run_store.h"
#include "rig/daemon/version.h"
#include "rig/proto/run_format.h"
#include "rig/records/report_history.h"

namespace rig::daemon {

namespace fs = std::filesystem;
using json = nlohmann::json;

std::string report_figures(const Run& run, const fs::path& dir, const std::string& id) {
  if (!calib::gnuplot_available())
    return "figures: not drawn: gnuplot not found on PATH (install gnuplot-nox, or see "
           "setup.sh); the text above is the whole report\n";
  std::string out = "figures:\n";
  const fs::path figs = dir / "figures";
  std::error_code ec;
  fs::create_directories(figs, ec);
  auto draw = [&](const char* name, const char* what, auto&& make) {
    try {
      calib::write_figure(figs / name, make());
      out += "  figures/" + std::string(name) + ": " + what + "\n";
    } catch (const std::exception& e) {
      out += "  figures/" + std::string(name) + ": not drawn: " + e.what() + "\n";
    }
  };
  draw("dwell_fits.png", "velocity error of each dwell (uncompensated) with its fit", [&] {
    return calib::dwell_fit_figure(
        run, Compensator{}, "run " + id + ": dwell velocity error and fit (before calibration)");
  });
  draw("table_angles.png", "reported turntable angles over the run",
       [&] { return calib::table_angles_figure(run, "run " + id + ": turntable angles"); });
  return out;
}

namespace {

/// One estimator's solution of the run: its calibration record, its
/// diagnostics (calibration.json's extra keys), the report's heading and
/// the quality checks' problems.
struct MethodSolution {
  std::string method;
  Calibration cal;
  json summary;
  std::string heading;
  std::vector<std::string> problems;
};

MethodSolution solve_with(const Run& run, const std::string& method, const TermSet& terms) {
  MethodSolution m;
  m.method = method;
  char b[160];
  if (method == "kalman") {
    KalmanSolveOptions ko;
    ko.threads = 2;
    ko.terms = terms;
    const KalmanResult k = solve_kalman(run, ko);
    m.cal = kalman_calibration(k);
    m.summary = json::parse(kalman_summary_json(k));
    m.problems = solve_problems(k);
    std::snprintf(b, sizeof b, "%d passes, rank %d, condition %.4g, noise-model factor %.2f",
                  k.iterations, k.observability.rank, k.observability.condition,
                  k.noise_model_factor);
  } else {
    SolveOptions so;
    so.threads = 2;
    so.terms = terms;
    const SystematicResult sys = solve_systematic(run, so);
    m.cal = systematic_calibration(sys, "systematic");
    m.summary = json::parse(systematic_summary_json(sys));
    m.problems = solve_problems(sys);
    std::snprintf(b, sizeof b, "%d iterations, rank %d, condition %.4g, noise-model factor %.2f",
                  sys.iterations, sys.rank, sys.condition, sys.noise_model_factor);
  }
  m.heading = method + " calibration (" + std::to_string(run.steps.size()) + " steps, " + b +
              ", terms " + terms.str() + ")";
  return m;
}

/// calibration.json (the first method's, the other methods' and the
/// separated solution beside it) and report.txt with its figures, for a
/// result that passed the checks.
void write_calibration_and_report(const Run& run, const MethodSolution& first, const json& others,
                                  const std::string& others_report, const fs::path& dir,
                                  const std::string& id) {
  json extra = first.summary;
  extra["run"] = id;
  extra["steps"] = run.steps.size();
  for (const auto& [k, v] : others.items()) extra[k] = v;
  std::string report = "rigd run " + id + ": " + first.heading + "\n" +
                       calibration_table(first.cal) + "\n" + others_report;
  try {
    const SeparatedResult sep = solve_separated(run);
    Calibration sep_cal;
    sep_cal.method = "separated";
    sep_cal.parameters = sep.estimate;
    sep_cal.sigma = sep.sigma;
    sep_cal.has_sigma = true;
    extra["separated"] = json::parse(calibration_json_text(sep_cal));
    report += "separated calibration (trusts the turntable's angles)\n" +
              parameter_table(sep.estimate.k, sep.sigma) + "\n";
  } catch (const std::exception& e) {
    extra["separated"] = {{"error", e.what()}};
    report += std::string("separated calibration: not possible: ") + e.what() + "\n";
  }
  write_calibration(dir / "calibration.json", first.cal, extra.dump());
  report += report_figures(run, dir, id);
  {
    std::ofstream o(dir / "report.txt");
    o << report;
  }
}

/// report.html beside report.txt (calib/README.md "HTML report"), with the
/// solve's `result` over outcome.json's (still "pending" on disk); a
/// failure to write it is noted in report.txt, never fatal. Files the
/// report shows (acceptance.json) must be written before it.
void write_html_report(const Run& run, const fs::path& dir, const json& result,
                       const std::string& records_url) {
  try {
    calib::ReportData d = calib::load_report_data(dir, &run);
    if (!records_url.empty()) records::add_unit_history(d, dir, records_url);
    if (!d.outcome.is_object()) d.outcome = json::object();
    for (const auto& [k, v] : result.items()) d.outcome[k] = v;
    d.generator = std::string("rigd ") + kVersion;
    calib::write_report_html(dir, std::move(d));
  } catch (const std::exception& e) {
    std::ofstream(dir / "report.txt", std::ios::app)
        << "report.html: not written: " << e.what() << "\n";
  }
}

/// The solver's complaint about an aborted run's steps, put down to the
/// abort: "the plan leaves X unobservable (rank R of 21 from N steps); add
/// rotations ..." -> "the run was aborted after N of M steps: the steps
/// recorded leave X unobservable (rank R of 21 from N steps); ...".
std::string aborted_run_problem(std::string problem, int recorded, int planned) {
  // "the plan leaves" (slope method), "the run leaves" (Kalman method).
  for (const std::string_view leaves : {"the plan leaves ", "the run leaves "}) {
    if (problem.rfind(leaves, 0) != 0) continue;
    problem = "the steps recorded leave " + problem.substr(leaves.size());
    problem = problem.substr(0, problem.find("; add rotations")) +
              "; the whole plan observes them: run it again to calibrate";
    break;
  }
  return "the run was aborted after " + std::to_string(recorded) + " of " +
         std::to_string(planned) + " steps: " + problem;
}

}  // namespace

json solve_run_directory(const fs::path& dir, const std::string& id, int steps_planned,
                         const RunSolveSettings& settings,
                         const std::function<void(json& result, const Run& run)>& before_html,
                         const std::string& records_url) {
  json result = {{"solve", "failed"}};
  try {
    if (settings.methods.empty()) throw InputError("no calibration method configured");
    const std::string& method = settings.methods.front();
    result["solve_method"] = method;
    result["solve_terms"] = settings.terms.str();
    const Run run = read_run(dir);
    result["imu_samples"] = run.imu.size();
    if (run.steps.empty()) throw InputError("no completed step to solve");
    const auto t0 = std::chrono::steady_clock::now();
    // The same quality gate as `rigcal solve` (calib/README.md "Quality
    // checks"): outlier samples, no convergence or a noise-model factor
    // too high leave the recording but write no calibration.
    std::vector<std::string> problems;
    const std::vector<ImuOutlier> outliers = find_imu_outliers(run);
    for (const std::string& d : describe_outliers(run, outliers))
      problems.push_back("outlier: " + d);
    if (outliers.size() > kOutliersListed)
      problems.push_back("... and " + std::to_string(outliers.size() - kOutliersListed) +
                         " more outliers");
    for (const std::string& d : find_unfit_imu_samples(run)) problems.push_back("unfit: " + d);
    const MethodSolution first = [&] {
      try {
        return solve_with(run, method, settings.terms);
      } catch (const InputError& e) {
        const int recorded = static_cast<int>(run.steps.size());
        if (recorded >= steps_planned) throw;
        throw InputError(aborted_run_problem(e.what(), recorded, steps_planned));
      }
    }();
    for (const auto& p : first.problems) problems.push_back(p);
    // The other methods, beside the first: their failure or problems are
    // noted with them and do not refuse the first one's calibration.
    json others = json::object();
    std::string others_report;
    for (size_t i = 1; i < settings.methods.size() && problems.empty(); ++i) {
      const std::string& m = settings.methods[i];
      try {
        const MethodSolution o = solve_with(run, m, settings.terms);
        json j = json::parse(calibration_json_text(o.cal, o.summary.dump()));
        if (!o.problems.empty()) j["problems"] = o.problems;
        others[m] = j;
        others_report += o.heading + ", beside it\n" + calibration_table(o.cal);
        for (const auto& p : o.problems) others_report += "  not fit to use: " + p + "\n";
        others_report += "\n";
      } catch (const std::exception& e) {
        others[m] = {{"error", e.what()}};
        others_report += m + " calibration: not possible: " + e.what() + "\n\n";
      }
    }
    const double solve_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!problems.empty()) {
      std::string report =
          "rigd run " + id + ": " + method + " calibration refused by the quality checks:\n";
      for (const auto& p : problems) report += "  " + p + "\n";
      report +=
          "no calibration.json written; inspect the recording, or solve it with\n"
          "  rigcal solve " +
          dir.string() + " --method " + method +
          (settings.terms.is_core() ? "" : " --terms " + settings.terms.str()) +
          " --force -o calibration.json\n"
          "to write it anyway, marked \"forced\"\n";
      std::ofstream(dir / "report.txt") << report;
      result["solve"] = "rejected";
      result["solve_s"] = solve_s;
      result["solve_problems"] = problems;
    } else {
      write_calibration_and_report(run, first, others, others_report, dir, id);
      result["solve"] = "done";
      result["solve_s"] = solve_s;
    }
    if (before_html) before_html(result, run);
    write_html_report(run, dir, result, records_url);
  } catch (const std::exception& e) {
    result["solve"] = "failed";
    result["solve_error"] = e.what();
  }
  return result;
}

std::vector<std::string> settle_interrupted_solves(const fs::path& storage_dir) {
  std::vector<std::string> ids;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(storage_dir, ec)) {
    if (!e.is_directory()) continue;
    json oc = read_json_file(e.path() / "outcome.json");
    if (!oc.is_object() || oc.value("solve", "") != "pending") continue;
    oc["solve"] = "failed";
    oc["solve_error"] =
        "rigd stopped during the end-of-run solve; solve the recording with "
        "`rigcal solve " +
        e.path().string() + "`";
    try {
      write_json_atomic(e.path() / "outcome.json", oc);
      ids.push_back(e.path().filename().string());
    } catch (const std::exception&) {
      // A read-only or full store: the run stays "pending"; rigd still starts.
    }
  }
  return ids;
}

}  // namespace rig::daemon
