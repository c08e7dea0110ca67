// rigcal solve RUN_DIR [-o calibration.json] [--method systematic|separated|kalman] [--force]
//              [--from-candump RUN_DIR/bus.log] [--terms core+Ka2] [--fix NAME=VALUE ...]
// Exit 3 (no calibration written) when the run has outlier samples or the
// systematic solve did not converge or its noise-model factor is too high;
// --force writes it anyway with "forced": true and the reason. --acceptance
// checks it against limits; --record adds it to the records database.
#include <chrono>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "commands.h"
#include "rig/calib/kalman_solver.h"
#include "rig/calib/report.h"
#include "rig/calib/run_quality.h"
#include "rig/calib/separated_solver.h"
#include "rig/calib/systematic_solver.h"
#include "rig/proto/run_format.h"
#include "rig/records/store.h"

namespace rig::rigcal {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct SolveArgs {
  std::string run_dir;
  std::string output;
  std::string method = "systematic";
  std::string truth;
  std::string from_candump;  ///< the IMU from this capture instead of imu.csv
  int iterations = 8;
  int threads = 0;
  bool quiet = false;
  bool force = false;
  bool record = false;     ///< add the calibration to the records database
  std::string records;     ///< its URL ("" = $RIGD_RECORDS or the default)
  std::string acceptance;  ///< acceptance limits file ("" = none)
  std::string terms = "core";
  std::vector<std::string> fix;
};

int cmd_solve(const SolveArgs& a) {
  // Options first: a bad --terms / --fix is exit 2 before any work.
  const rig::TermSet terms = rig::TermSet::parse(a.terms, "--terms");
  std::vector<rig::FixedTerm> fixed;
  for (const std::string& f : a.fix) fixed.push_back(rig::parse_fixed_term(f, "--fix"));
  if (a.method == "separated" && (!terms.is_core() || !fixed.empty()))
    throw rig::InputError("--method " + a.method +
                          " solves the 21 core terms only; leave out --terms/--fix or use "
                          "--method systematic");
  std::optional<rig::TermVec> truth;
  if (!a.truth.empty()) truth = rig::read_calibration(a.truth).all_errors().k;
  const auto t0 = Clock::now();
  rig::CaptureCounters cc;
  rig::Run run = a.from_candump.empty()
                     ? rig::read_run(a.run_dir)
                     : rig::read_run_from_capture(a.run_dir, a.from_candump, &cc);
  const double t_parse = seconds_since(t0);
  if (!a.quiet && !a.from_candump.empty())
    std::fprintf(stderr,
                 "rigcal: %s: %llu frames, %llu bad (dropped), %llu samples lost, %llu foreign\n",
                 a.from_candump.c_str(), static_cast<unsigned long long>(cc.frames),
                 static_cast<unsigned long long>(cc.bad), static_cast<unsigned long long>(cc.lost),
                 static_cast<unsigned long long>(cc.foreign));
  if (!a.quiet)
    std::fprintf(stderr, "rigcal: read %zu IMU samples, %zu steps in %.2f s\n", run.imu.size(),
                 run.steps.size(), t_parse);
  std::vector<std::string> problems;
  nlohmann::json extra = nlohmann::json::object();
  // The checks of the data: each lists what it found and what --force does
  // with it; without --force any finding refuses the run, all named.
  std::vector<std::string> refused;
  const auto found = [&](const std::string& what, const std::string& forced_as) {
    if (a.force)
      problems.push_back(what + ", " + forced_as);
    else
      refused.push_back(what + " (--force solves with them " + forced_as + ")");
  };
  const std::vector<rig::ImuOutlier> outliers = rig::find_imu_outliers(run);
  if (!outliers.empty()) {
    nlohmann::json listed = nlohmann::json::array();
    for (const std::string& d : rig::describe_outliers(run, outliers)) {
      std::fprintf(stderr, "rigcal: outlier: %s\n", d.c_str());
      listed.push_back(d);
    }
    if (outliers.size() > rig::kOutliersListed)
      std::fprintf(stderr, "rigcal: ... and %zu more outliers\n",
                   outliers.size() - rig::kOutliersListed);
    found(std::to_string(outliers.size()) + " outlier IMU sample(s)",
          "replaced by their neighbours' mean");
    if (a.force) rig::replace_imu_outliers(run, outliers);
    extra["outliers"] = listed;
  }
  if (const auto unfit = rig::find_unfit_imu_samples(run); !unfit.empty()) {
    for (const std::string& d : unfit) std::fprintf(stderr, "rigcal: unfit: %s\n", d.c_str());
    found(std::to_string(unfit.size()) + " run(s) of IMU samples flagged unfit",
          "used as recorded");
    extra["unfit_imu_samples"] = unfit;
  }
  if (!refused.empty()) {
    std::string what;
    for (const auto& r : refused) what += (what.empty() ? "" : "; ") + r;
    std::fprintf(stderr,
                 "rigcal: error: %s in %s; no calibration solved or written. Record the run "
                 "again, or give --force\n",
                 what.c_str(), a.run_dir.c_str());
    return rig::kExitRejected;
  }
  rig::Calibration cal;
  cal.method = a.method;
  cal.has_sigma = true;
  if (a.method == "systematic") {
    rig::SolveOptions opt;
    opt.max_iterations = a.iterations;
    opt.threads = a.threads;
    opt.terms = terms;
    opt.fixed = fixed;
    if (!a.quiet)
      opt.progress = [](int it, double worst) {
        std::fprintf(stderr, "rigcal: iteration %d: largest update %.3g sigma\n", it, worst);
      };
    const auto t1 = Clock::now();
    const rig::SystematicResult r = rig::solve_systematic(run, opt);
    const double t_solve = seconds_since(t1);
    cal = rig::systematic_calibration(r, a.method);
    extra.update(nlohmann::json::parse(rig::systematic_summary_json(r)));
    for (const auto& p : rig::solve_problems(r)) problems.push_back(p);
    if (!a.quiet)
      std::fprintf(stderr,
                   "rigcal: %s after %d iteration(s), solve %.2f s; Y2 residual %.3g m/s^2, "
                   "noise-model factor %.2f\n",
                   r.converged ? "converged" : "NOT converged", r.iterations, t_solve,
                   r.residual_sigma_mps2, r.noise_model_factor);
  } else if (a.method == "kalman") {
    rig::KalmanSolveOptions opt;
    opt.max_iterations = a.iterations;
    opt.threads = a.threads;
    opt.terms = terms;
    opt.fixed = fixed;
    if (!a.quiet)
      opt.progress = [](int it, double worst) {
        std::fprintf(stderr, "rigcal: pass %d: largest update %.3g sigma\n", it, worst);
      };
    const auto t1 = Clock::now();
    const rig::KalmanResult r = rig::solve_kalman(run, opt);
    const double t_solve = seconds_since(t1);
    cal = rig::kalman_calibration(r);
    extra.update(nlohmann::json::parse(rig::kalman_summary_json(r)));
    for (const auto& p : rig::solve_problems(r)) problems.push_back(p);
    if (!a.quiet)
      std::fprintf(stderr,
                   "rigcal: %s after %d pass(es), solve %.2f s; rank %d, condition %.4g, "
                   "noise-model factor %.2f\n",
                   r.converged ? "converged" : "NOT converged", r.iterations, t_solve,
                   r.observability.rank, r.observability.condition, r.noise_model_factor);
  } else {
    const rig::SeparatedResult r = rig::solve_separated(run);
    cal.parameters = r.estimate;
    cal.sigma = r.sigma;
    extra["static_windows"] = r.static_windows;
    extra["rotations"] = r.rotations;
    extra["accel_residual_mps2"] = r.accel_residual_mps2;
    extra["gyro_residual_rad"] = r.gyro_residual_rad;
  }
  std::fputs(rig::calibration_table(cal, truth).c_str(), stdout);
  std::string reason;
  for (const auto& p : problems) reason += (reason.empty() ? "" : "; ") + p;
  if (!problems.empty() && !a.force) {
    std::fprintf(stderr,
                 "rigcal: error: the calibration is not fit to use (%s); none written. Give "
                 "--force to write it anyway, marked \"forced\"\n",
                 reason.c_str());
    return rig::kExitRejected;
  }
  if (!problems.empty()) {
    cal.forced = true;
    cal.reason = reason;
    std::fprintf(stderr, "rigcal: warning: --force: %s\n", reason.c_str());
  }
  if (!a.output.empty()) {
    rig::write_calibration(a.output, cal, extra.dump());
    if (!a.quiet)
      std::fprintf(stderr, "rigcal: wrote %s%s\n", a.output.c_str(),
                   cal.forced ? " (marked \"forced\")" : "");
  }
  if (a.record || !a.acceptance.empty())
    return accept_and_record(
        a.run_dir, nlohmann::json::parse(rig::calibration_json_text(cal, extra.dump())),
        a.acceptance, a.record ? rig::records::resolve_records_url(a.records) : "", &run);
  return rig::kExitOk;
}

}  // namespace

Command add_solve_command(CLI::App& app) {
  auto a = std::make_shared<SolveArgs>();
  auto* solve = app.add_subcommand("solve", "calibrate a recorded run directory");
  solve->add_option("run_dir", a->run_dir, "rig-run/1 directory")->required();
  solve->add_option("-o,--output", a->output, "write rig-calibration/1 here");
  solve->add_option("--method", a->method, "systematic (slope method), separated or kalman")
      ->check(CLI::IsMember({"systematic", "separated", "kalman"}));
  solve->add_option("--iterations", a->iterations, "maximum iterations (systematic, kalman)")
      ->check(CLI::Range(1, 50));
  solve->add_option(
      "--terms", a->terms,
      "term set to estimate: core, Ka2, lever, tGA, gsens, all joined with + "
      "(e.g. core+Ka2; the slope method refuses lever and tGA unless --fix pins them)");
  solve->add_option("--fix", a->fix,
                    "NAME=VALUE (SI): pin a term instead of estimating it; repeatable "
                    "(e.g. --fix tGA=0.0005)");
  solve->add_option("--truth", a->truth, "rig-calibration/1 truth to compare against");
  solve->add_option("--threads", a->threads, "worker threads (0: one per core)");
  solve->add_option("--from-candump", a->from_candump,
                    "take the IMU samples from this capture (the run's bus.log, candump -L "
                    "format) instead of imu.csv, decoded with the IMU map run.json names");
  solve->add_flag("-q,--quiet", a->quiet, "no progress on stderr");
  solve->add_flag("--force", a->force,
                  "write the calibration even when a quality check fails (outliers, not "
                  "converged, noise-model factor too high), marked \"forced\"");
  solve->add_option("--acceptance", a->acceptance,
                    "acceptance limits file ([acceptance] TOML): PASS/FAIL per term");
  solve->add_flag(
      "--record", a->record,
      "add the calibration to the records database (replacing the run's earlier record)");
  solve->add_option("--records", a->records,
                    "records database URL (a SQLite file or postgresql://...; default "
                    "$RIGD_RECORDS, else /var/lib/rigd/runs/records.db)");
  return [solve, a]() -> int { return *solve ? cmd_solve(*a) : -1; };
}

}  // namespace rig::rigcal
