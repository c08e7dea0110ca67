// rigcal design --budget 30min [--scenario paper|FILE] [--terms core]
//               [--method systematic|kalman] [--objective worst|d-optimal]
//               [--targets FILE] [--table FILE] [--seed N] [--threads N] -o plan.toml:
// search a calibration plan that fits the budget on the table and minimises
// the predicted sigma (rig/calib/plan_design.h); print the search's
// progress on stderr and the predicted sigma table; write the plan file.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>

#include "commands.h"
#include "rig/calib/design_files.h"
#include "rig/calib/kalman_solver.h"
#include "rig/calib/least_squares.h"
#include "rig/calib/plan_design.h"
#include "rig/calib/systematic_solver.h"
#include "rig/sim/scenario.h"
#include "rig/studies/scenario_rig.h"

namespace rig::rigcal {
namespace {

struct DesignArgs {
  std::string budget;
  std::string scenario = "paper";
  std::string terms = "core";
  std::string method = "systematic";
  std::string objective = "worst";
  std::string targets, table, output;
  std::string evaluate;  ///< a plan to predict instead of searching
  uint64_t seed = 1;
  int threads = 0;
  int iterations = 160;
};

/// The scenario's table with the table file's limits over it.
DesignTable design_table(const sim::Scenario& s, const std::string& table_file) {
  DesignTable t;
  t.rig = studies::scenario_nominal_rig(s);
  t.settle_s = s.timing.settle_s;
  if (table_file.empty()) return t;
  const TableFile f = read_table_file(table_file);
  if (f.settle_s) t.settle_s = *f.settle_s;
  for (int a = 0; a < base::kNumAxes; ++a) {
    const TableAxisFile& x = f.axes[a];
    t.moves[a] = x.moves;
    if (x.max_rate_radps) t.rig.axes[a].max_rate_radps = *x.max_rate_radps;
    if (x.max_accel_radps2) t.rig.axes[a].max_accel_radps2 = *x.max_accel_radps2;
    t.cable_wrap_rad[a] = x.cable_wrap_rad;
    // A wrapped axis reaches positions by their absolute angle (unwinds).
    t.rig.axes[a].soft_limited = x.cable_wrap_rad.has_value();
  }
  return t;
}

/// Default targets: the slope method's sigma on the paper plan (the paper's
/// timing, this scenario's rig and noise), the Kalman sigma there for terms
/// the slope method does not observe on it.
TermVec default_targets(const DesignTable& t, const NoiseDensities& q, const TermSet& terms) {
  const NominalTrajectory paper(equal_interval_plan(), PlanTiming{}, t.rig);
  PlanCovarianceOptions po;
  po.terms = terms;
  TermVec target = TermVec::Zero();
  bool slope_ok = !terms.has(TermGroup::lever) && !terms.has(TermGroup::tGA);
  if (slope_ok) {
    const PlanCovariance s = predict_systematic(paper, q, po);
    if (s.observable()) return s.sigma;
  }
  const PlanCovariance k = predict_kalman(paper, q, po);
  for (int i : terms.indices()) target[i] = k.sigma[i];
  if (slope_ok) {
    // Terms the slope method observes on its own keep its sigma.
    PlanCovarianceOptions core;
    const PlanCovariance s = predict_systematic(paper, q, core);
    if (s.observable())
      for (int i = 0; i < kNumParams; ++i) target[i] = s.sigma[i];
  }
  return target;
}

void print_sigma_table(const PlanCovariance& c, const TermVec& targets) {
  std::printf("%-6s %-8s %12s %12s %8s\n", "term", "unit", "sigma", "target", "ratio");
  for (int i : c.estimated) {
    const double u = term_unit_si(i);
    std::printf("%-6s %-8s %12.5g %12.5g %8.3f\n", std::string(kTermNames[i]).c_str(),
                std::string(term_unit_name(i)).c_str(), c.sigma[i] / u, targets[i] / u,
                c.sigma[i] / targets[i]);
  }
}

/// --evaluate: the predicted sigma of a given plan (paper, psins or a file).
int cmd_evaluate(const DesignArgs& a, const DesignTable& table, const DesignOptions& opt) {
  Plan plan = a.evaluate == "paper"   ? equal_interval_plan()
              : a.evaluate == "psins" ? psins_style_plan()
                                      : read_plan_file(a.evaluate);
  PlanTiming timing;  // the paper's windows and rate where the plan gives none
  timing.settle_s = table.settle_s;
  const NominalTrajectory traj(plan, timing, table.rig);
  PlanCovarianceOptions po;
  po.terms = opt.terms;
  const PlanCovariance c = predict_plan_covariance(opt.method, traj, opt.q, po);
  std::printf("plan %s: %d steps, %.1f min, predicted (not measured) with the %s method\n",
              plan.name.c_str(), plan.step_count(), c.duration_s / 60, a.method.c_str());
  if (!c.observable()) {
    std::printf("unobservable: %s (rank %d of %d)\n",
                join_names(c.unobservable, term_names()).c_str(), c.rank,
                static_cast<int>(c.estimated.size()));
    return kExitUsage;
  }
  std::printf("  worst sigma/target %.3f, geometric mean %.3f, rank %d, condition %.3g\n",
              design_worst_normalised(c, opt.targets),
              std::exp(design_log_det(c, opt.targets) / (2.0 * c.estimated.size())), c.rank,
              c.condition);
  print_sigma_table(c, opt.targets);
  return kExitOk;
}

int cmd_design(const DesignArgs& a) {
  if (a.evaluate.empty() && a.budget.empty())
    throw InputError("--budget is required (e.g. --budget 30min)");
  if (a.evaluate.empty() && a.output.empty())
    throw InputError("-o is required: the plan file to write");
  const double budget_s = a.evaluate.empty() ? parse_budget(a.budget) : 0.0;
  const sim::Scenario s = sim::load_scenario(a.scenario);
  DesignOptions opt;
  opt.budget_s = budget_s;
  opt.method = parse_plan_method(a.method);
  opt.terms = TermSet::parse(a.terms, "--terms");
  if (opt.method == PlanMethod::systematic &&
      (opt.terms.has(TermGroup::lever) || opt.terms.has(TermGroup::tGA)))
    throw InputError("--terms " + opt.terms.str() +
                     ": the slope method does not observe lever or tGA (they act only while "
                     "the table turns); drop them or use --method kalman");
  opt.objective = parse_design_objective(a.objective);
  opt.q = studies::scenario_noise_densities(s);
  opt.seed = a.seed;
  opt.threads = a.threads;
  opt.iterations = a.iterations;
  const DesignTable table = design_table(s, a.table);
  opt.targets = default_targets(table, opt.q, opt.terms);
  if (!a.targets.empty()) {
    const TargetsFile tf = read_targets_file(a.targets);
    for (const auto& [i, v] : tf.targets) {
      if (!opt.terms.contains(i))
        throw InputError(a.targets + ": " + std::string(kTermNames[i]) +
                         " is not in the term set " + opt.terms.str() +
                         "; remove it or add its group to --terms");
      opt.targets[i] = v;
    }
  }
  for (int i : opt.terms.indices())
    if (!(opt.targets[i] > 0))
      throw InputError("no default target for " + std::string(kTermNames[i]) +
                       " (the paper plan does not observe it); give one in --targets");
  if (!a.evaluate.empty()) return cmd_evaluate(a, table, opt);
  std::fprintf(stderr,
               "design: budget %.1f min, method %s, terms %s, objective %s, seed %llu, "
               "scenario %s\n",
               budget_s / 60, a.method.c_str(), opt.terms.str().c_str(), a.objective.c_str(),
               static_cast<unsigned long long>(a.seed), s.name.c_str());
  opt.progress = [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); };
  DesignResult r = design_plan(table, opt);
  char name[128];
  std::snprintf(name, sizeof name, "design-%.0fmin-%s-%s-seed%llu", budget_s / 60, a.method.c_str(),
                opt.terms.str().c_str(), static_cast<unsigned long long>(a.seed));
  r.plan.name = name;
  std::fprintf(stderr, "design: %d plans evaluated in %.1f s\n", r.evaluations, r.seconds);

  const double duration = r.covariance.duration_s;
  std::printf("plan %s: %s, %d steps, %.1f min (budget %.1f min)\n", name, r.structure.c_str(),
              r.plan.step_count(), duration / 60, budget_s / 60);
  std::printf("predicted (not measured) with the %s method, scenario %s noise:\n", a.method.c_str(),
              s.name.c_str());
  std::printf("  worst sigma/target %.3f, geometric mean %.3f, rank %d, condition %.3g\n",
              r.worst_normalised, r.geometric_normalised, r.covariance.rank,
              r.covariance.condition);
  print_sigma_table(r.covariance, opt.targets);
  char comment[512];
  std::snprintf(comment, sizeof comment,
                "rigcal design --budget %s --method %s --terms %s --objective %s --seed %llu\n"
                "%s, %.1f min; predicted worst sigma/target %.3f (predicted, not measured)",
                a.budget.c_str(), a.method.c_str(), opt.terms.str().c_str(), a.objective.c_str(),
                static_cast<unsigned long long>(a.seed), r.structure.c_str(), duration / 60,
                r.worst_normalised);
  const std::string text = plan_file_text(r.plan, comment);
  // The file must load as it is: parse it back before writing.
  (void)parse_plan_text(text, a.output);
  std::ofstream out(a.output);
  if (!(out << text) || !(out.flush()))
    throw std::runtime_error(a.output + ": cannot write the plan file");
  std::printf("wrote %s\n", a.output.c_str());
  return kExitOk;
}

}  // namespace

Command add_design_command(CLI::App& app) {
  auto a = std::make_shared<DesignArgs>();
  auto* c = app.add_subcommand(
      "design", "search a calibration plan for a time budget and write it (predicted sigma)");
  c->add_option("--budget", a->budget, "table time: 1200s, 20min or 1.5h");
  c->add_option("--scenario", a->scenario, "paper or a scenario file: rig, site and IMU noise");
  c->add_option("--terms", a->terms,
                "term set: core, core+Ka2, core+gsens, ... (lever and tGA with --method kalman)");
  c->add_option("--method", a->method, "estimator: systematic (slope method) or kalman");
  c->add_option("--objective", a->objective,
                "worst (largest sigma/target) or d-optimal (log det of the normalised covariance)");
  c->add_option("--targets", a->targets, "TOML NAME = value, engineering units (calib/README.md)");
  c->add_option("--table", a->table, "TOML table limits (calib/README.md \"Designing a plan\")");
  c->add_option("--seed", a->seed, "search seed (the result depends on it only)");
  c->add_option("--threads", a->threads, "search threads (0: up to 2)")
      ->check(CLI::NonNegativeNumber);
  c->add_option("--iterations", a->iterations, "hill-climbing changes per chain length")
      ->check(CLI::Range(0, 100000));
  c->add_option("-o,--output", a->output, "plan file to write (TOML)");
  c->add_option("--evaluate", a->evaluate,
                "no search: the predicted sigma of paper, psins or a plan file");
  return [c, a]() -> int { return *c ? cmd_design(*a) : -1; };
}

}  // namespace rig::rigcal
