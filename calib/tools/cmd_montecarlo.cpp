// rigcal montecarlo [--scenario paper|FILE] [--runs 100] [--jobs N] [--seed S] [-o DIR]
//                   [--method systematic|kalman] [--terms core+Ka2 ...] [--plan FILE]:
// emulate and solve many runs in memory, both methods (and the Kalman
// estimator with --method kalman, beside its Cramer-Rao bound; the slope
// method with more term sets with --terms, and the Kalman estimator with
// each of them too with --method kalman); error statistics
// against the truth beside the paper's Table 3; montecarlo.json, a CSV of
// every run's errors and histogram figures.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "commands.h"
#include "figures.h"
#include "paper_reference.h"
#include "rig/calib/kalman_solver.h"
#include "rig/proto/plan.h"
#include "rig/sim/scenario.h"
#include "rig/studies/cramer_rao_scenario.h"
#include "rig/studies/montecarlo.h"
#include "study_util.h"

namespace rig::rigcal {
namespace {

struct MonteCarloArgs {
  std::string scenario = "paper";
  std::string output = ".";
  std::string method = "systematic";
  int runs = 100;
  int jobs = 0;
  uint64_t seed = 1;
  bool no_figures = false;
  bool quiet = false;
  std::vector<std::string> terms;  ///< extra term sets (slope method; Kalman with --method kalman)
  std::string plan;                ///< plan file replacing the scenario's plan
};

/// "N of M runs refused (seeds ...): <first reason>" when an estimator
/// refused some.
std::string refused_line(int refused, int runs, const std::string& reason,
                         const std::vector<uint64_t>& seeds) {
  std::string s;
  for (size_t i = 0; i < seeds.size() && i < 10; ++i)
    s += (i ? " " : "") + std::to_string(seeds[i]);
  if (seeds.size() > 10) s += " ...";
  return std::to_string(refused) + " of " + std::to_string(runs) +
         " runs refused, left out of the statistics (seeds " + s + "); the first: " + reason;
}

nlohmann::json term_set_json(const rig::studies::TermSetStats& st) {
  nlohmann::json p = nlohmann::json::object();
  for (int i : st.terms.indices())
    p[std::string(kTermNames[i])] = {
        {"rms", st.rms[i]}, {"mean", st.mean[i]}, {"sigma", st.sigma[i]}};
  nlohmann::json j = {{"method", st.method},
                      {"terms", st.terms.str()},
                      {"not_converged", st.not_converged},
                      {"refused", st.refused},
                      {"refused_seeds", st.refused_seeds},
                      {"not_converged_seeds", st.not_converged_seeds},
                      {"parameters", p}};
  if (st.refused) j["refusal"] = st.refusal;
  return j;
}

/// A term set's statistics beside the same estimator's over the 21 (`core`).
void print_term_set(const rig::studies::TermSetStats& st, const rig::studies::ErrorStats& core,
                    int runs) {
  const bool kalman = st.method == "kalman";
  std::printf("\n%s, terms %s (%d not converged) beside %s-21:\n",
              kalman ? "Kalman estimator" : "slope method", st.terms.str().c_str(),
              st.not_converged, kalman ? "Kalman" : "slope");
  if (st.refused)
    std::printf("%s\n", refused_line(st.refused, runs, st.refusal, st.refused_seeds).c_str());
  if (st.refused == runs) return;
  std::printf("%-5s %-7s |%10s%10s%10s%8s |%10s%10s\n", "param", "unit", "mean", "RMS", "sigma",
              "RMS/sig", "21 mean", "21 RMS");
  for (int i : st.terms.indices()) {
    const double u = term_unit_si(i);
    std::printf("%-5s %-7s |%s%s%s%s |%s%s\n", std::string(kTermNames[i]).c_str(),
                std::string(term_unit_name(i)).c_str(), col(st.mean[i] / u).c_str(),
                col(st.rms[i] / u).c_str(), col(st.sigma[i] / u).c_str(),
                col(st.rms[i] / st.sigma[i], 8, 2).c_str(),
                col(i < kNumParams ? core.mean[i] / u : NAN).c_str(),
                col(i < kNumParams ? core.rms[i] / u : NAN).c_str());
  }
}

nlohmann::json stats_json(const rig::studies::ErrorStats& st) {
  nlohmann::json j = nlohmann::json::object();
  for (int i = 0; i < kNumParams; ++i)
    j[std::string(kParamNames[i])] = {
        {"rms", st.rms[i]}, {"mean", st.mean[i]}, {"sigma", st.sigma[i]}};
  return j;
}

/// One object of montecarlo.json "estimators" for a core-21 estimator.
nlohmann::json core_estimator_json(const char* method, const nlohmann::json& parameters) {
  return {{"method", method}, {"terms", "core"}, {"parameters", parameters}};
}

void print_table(const rig::studies::MonteCarloResult& r, int runs, bool with_paper) {
  const ParamVec t3 = paper::table3_rms();
  std::printf("%d runs, errors = estimate - truth; sigma = mean predicted 1-sigma\n", runs);
  std::printf("%-5s %-6s |%10s%10s%10s%8s%10s |%10s%10s%10s%8s\n", "", "", "systematic", "", "", "",
              "paper", "separated", "", "", "");
  std::printf("%-5s %-6s |%10s%10s%10s%8s%10s |%10s%10s%10s%8s\n", "param", "unit", "mean", "RMS",
              "sigma", "RMS/sig", "T3 RMS", "mean", "RMS", "sigma", "RMS/sig");
  for (int i = 0; i < kNumParams; ++i) {
    const auto& s = r.systematic;
    const auto& p = r.separated;
    std::printf("%-5s %-6s |%s%s%s%s%s |%s%s%s%s\n", std::string(kParamNames[i]).c_str(),
                std::string(param_unit_name(i)).c_str(), col(eng(s.mean, i)).c_str(),
                col(eng(s.rms, i)).c_str(), col(eng(s.sigma, i)).c_str(),
                col(s.rms[i] / s.sigma[i], 8, 2).c_str(),
                col(with_paper ? eng(t3, i) : NAN).c_str(), col(eng(p.mean, i)).c_str(),
                col(eng(p.rms, i)).c_str(), col(eng(p.sigma, i)).c_str(),
                col(p.rms[i] / p.sigma[i], 8, 2).c_str());
  }
}

/// The Kalman estimator's statistics beside the Cramer-Rao bound.
void print_kalman_table(const rig::studies::ErrorStats& k, const ParamVec& bound, int runs) {
  std::printf("\nKalman estimator; CRB = Cramer-Rao bound of the plan from all samples\n");
  if (k.refused)
    std::printf("%s\n", refused_line(k.refused, runs, k.refusal, k.refused_seeds).c_str());
  if (k.refused == runs) return;
  std::printf("%-5s %-6s |%10s%10s%10s%8s%10s%8s\n", "param", "unit", "mean", "RMS", "sigma",
              "RMS/sig", "CRB", "RMS/CRB");
  for (int i = 0; i < kNumParams; ++i)
    std::printf("%-5s %-6s |%s%s%s%s%s%s\n", std::string(kParamNames[i]).c_str(),
                std::string(param_unit_name(i)).c_str(), col(eng(k.mean, i)).c_str(),
                col(eng(k.rms, i)).c_str(), col(eng(k.sigma, i)).c_str(),
                col(k.rms[i] / k.sigma[i], 8, 2).c_str(), col(eng(bound, i)).c_str(),
                col(k.rms[i] / bound[i], 8, 2).c_str());
}

void write_csv(const std::filesystem::path& file, const rig::studies::MonteCarloResult& r) {
  std::ofstream out(file);
  out.precision(10);
  out << "run,seed,sys_converged,sys_iterations,sys_residual_sigma_mps2";
  for (const char* m : {"sys_", "sep_"})
    for (auto n : kParamNames) out << ',' << m << n;
  for (auto n : kParamNames) out << ",sys_sigma_" << n;
  out << '\n';
  for (const auto& run : r.runs) {
    out << run.index << ',' << run.seed << ',' << (run.sys_converged ? 1 : 0) << ','
        << run.sys_iterations << ',' << run.residual_sigma_mps2;
    for (int i = 0; i < kNumParams; ++i) out << ',' << run.sys_error[i];
    for (int i = 0; i < kNumParams; ++i) out << ',' << run.sep_error[i];
    for (int i = 0; i < kNumParams; ++i) out << ',' << run.sys_sigma[i];
    out << '\n';
  }
  if (!out.flush()) throw InputError("cannot write " + file.string());
}

void write_histograms(const std::filesystem::path& png, const rig::studies::MonteCarloResult& r,
                      bool separated, const std::string& scenario) {
  Figure fig;
  fig.title = std::string(separated ? "Separated" : "Systematic") + " calibration errors over " +
              std::to_string(r.runs.size()) + " runs (" + scenario +
              "), with the predicted 1-sigma";
  fig.columns = 6;
  fig.width_px = 2000;
  fig.height_px = 1300;
  const auto& st = separated ? r.separated : r.systematic;
  for (int i = 0; i < kNumParams; ++i) {
    std::vector<double> v;
    for (const auto& run : r.runs) v.push_back(eng(separated ? run.sep_error : run.sys_error, i));
    Panel p;
    p.title = std::string(kParamNames[i]) + ": RMS/sigma " + col(st.rms[i] / st.sigma[i], 0, 2);
    p.xlabel = "error (" + std::string(param_unit_name(i)) + ")";
    p.ylabel = "density";
    p.series = histogram_with_normal(v, eng(st.sigma, i), 15);
    fig.panels.push_back(std::move(p));
  }
  write_figure(png, fig);
}

int cmd_montecarlo(const MonteCarloArgs& a) {
  StudySetup setup = prepare_study(a.scenario, a.output, !a.no_figures);
  if (!a.plan.empty()) setup.scenario.plan = rig::read_plan_file(a.plan);
  const rig::sim::Scenario& s = setup.scenario;
  const auto& dir = setup.dir;
  ProgressBar bar(!a.quiet, "montecarlo");
  rig::studies::MonteCarloOptions opt;
  opt.runs = a.runs;
  opt.jobs = a.jobs;
  opt.seed = a.seed;
  opt.kalman = a.method == "kalman";
  for (const std::string& t : a.terms) {
    const TermSet set = TermSet::parse(t, "--terms");
    if (!opt.kalman && (set.has(TermGroup::lever) || set.has(TermGroup::tGA)))
      throw InputError("--terms " + set.str() +
                       ": the slope method cannot observe lever or tGA (they act only while the "
                       "table turns); add --method kalman to solve the set by the Kalman "
                       "estimator, or leave them out");
    opt.term_sets.push_back(set);
  }
  for (const TermSet& set : opt.term_sets)
    if (!a.quiet && (set.has(TermGroup::lever) || set.has(TermGroup::tGA)))
      std::fprintf(stderr,
                   "rigcal: --terms %s: the Kalman estimator only (the slope method cannot "
                   "observe lever or tGA)\n",
                   set.str().c_str());
  opt.progress = [&bar](int done, int total) { bar.update(done, total); };
  const rig::studies::MonteCarloResult r = rig::studies::run_monte_carlo(s, opt);
  print_table(r, a.runs, a.scenario == "paper");
  for (const auto& st : r.term_sets) print_term_set(st, r.systematic, a.runs);
  int not_converged = 0;
  for (const auto& run : r.runs) not_converged += run.sys_converged ? 0 : 1;
  std::printf(
      "%.1f s wall for %d runs (%.2f s per run per job); %d systematic run(s) not "
      "converged\n",
      r.seconds, a.runs,
      r.seconds * (a.jobs > 0 ? a.jobs : std::thread::hardware_concurrency()) / a.runs,
      not_converged);
  std::printf(
      "%s;\nthe paper's Table 3 beside ours: see calib/README.md \"Noise convention and the "
      "paper's figures\"\n",
      noise_line(s).c_str());
  nlohmann::json j;
  j["runs"] = a.runs;
  j["parameters"] = stats_json(r.systematic);
  j["separated"] = stats_json(r.separated);
  if (opt.kalman) {
    const ParamVec bound = rig::studies::scenario_cramer_rao_bound(s).sigma;
    print_kalman_table(r.kalman, bound, a.runs);
    for (const auto& st : r.kalman_term_sets) print_term_set(st, r.kalman, a.runs);
    j["kalman"] = stats_json(r.kalman);
    for (int i = 0; i < kNumParams; ++i)
      j["kalman"][std::string(kParamNames[i])]["cramer_rao"] = bound[i];
  }
  // One object per estimator run (the keys above stay for today's readers).
  nlohmann::json est = nlohmann::json::array();
  est.push_back(core_estimator_json("systematic", j["parameters"]));
  est.push_back(core_estimator_json("separated", j["separated"]));
  if (opt.kalman) {
    nlohmann::json k = core_estimator_json("kalman", j["kalman"]);
    k["refused"] = r.kalman.refused;
    k["refused_seeds"] = r.kalman.refused_seeds;
    if (r.kalman.refused) k["refusal"] = r.kalman.refusal;
    est.push_back(k);
  }
  for (const auto& st : r.term_sets) est.push_back(term_set_json(st));
  for (const auto& st : r.kalman_term_sets) est.push_back(term_set_json(st));
  j["estimators"] = est;
  write_json(dir / "montecarlo.json", j);
  write_csv(dir / "montecarlo_runs.csv", r);
  if (!a.no_figures) {
    write_histograms(dir / "montecarlo_systematic.png", r, false, s.name);
    write_histograms(dir / "montecarlo_separated.png", r, true, s.name);
  }
  if (!a.quiet) std::fprintf(stderr, "rigcal: wrote %s/montecarlo.json\n", dir.c_str());
  return kExitOk;
}

}  // namespace

Command add_montecarlo_command(CLI::App& app) {
  auto a = std::make_shared<MonteCarloArgs>();
  auto* c = app.add_subcommand("montecarlo",
                               "emulate and solve many runs (both methods); error statistics");
  c->add_option("--scenario", a->scenario, "paper or a scenario file (TOML)");
  c->add_option("--runs", a->runs, "number of runs")->check(CLI::Range(2, 100000));
  c->add_option("--jobs", a->jobs, "parallel runs (0: one per core)")->check(CLI::Range(0, 256));
  c->add_option("--seed", a->seed, "run i uses seed S + i");
  c->add_option("-o,--output", a->output, "output directory");
  c->add_option("--method", a->method,
                "systematic: the slope and separated methods; kalman: the Kalman estimator too")
      ->check(CLI::IsMember({"systematic", "kalman"}));
  c->add_option("--terms", a->terms,
                "also solve with this term set (core+Ka2, core+Ka2+lever+tGA, ...; repeatable): "
                "by the slope method (sets without lever and tGA) and, with --method kalman, by "
                "the Kalman estimator; one more object in montecarlo.json \"estimators\" per "
                "estimator");
  c->add_option("--plan", a->plan,
                "plan TOML file replacing the scenario's plan (its own windows and rates "
                "win over the scenario's [plan] timing)");
  c->add_flag("--no-figures", a->no_figures, "skip the PNG figures");
  c->add_flag("-q,--quiet", a->quiet, "no progress on stderr");
  return [c, a]() -> int { return *c ? cmd_montecarlo(*a) : -1; };
}

}  // namespace rig::rigcal
