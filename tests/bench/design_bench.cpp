// Predicted covariance of a plan (rig/calib/plan_covariance.h) and the
// design search (rig/calib/plan_design.h). Targets (issue 15): a 16-step
// plan's prediction under 10 ms on one core; a 30-min design under 2 min on
// 2 cores.
#include <benchmark/benchmark.h>

#include "rig/calib/plan_covariance.h"
#include "rig/calib/plan_design.h"
#include "rig/sim/scenario.h"
#include "rig/studies/scenario_rig.h"

namespace {

const rig::sim::Scenario& paper() {
  static const rig::sim::Scenario s = rig::sim::paper_scenario();
  return s;
}

void BM_PredictPaperPlan(benchmark::State& state) {
  const rig::sim::Scenario& s = paper();
  const rig::NominalRig rig = rig::studies::scenario_nominal_rig(s);
  const rig::NoiseDensities q = rig::studies::scenario_noise_densities(s);
  rig::PlanCovarianceOptions opt;
  static const char* const kSets[] = {"core", "core+Ka2", "core+gsens", "core+Ka2+lever+tGA"};
  opt.terms = rig::TermSet::parse(kSets[state.range(1)]);
  const auto method = state.range(0) ? rig::PlanMethod::kalman : rig::PlanMethod::systematic;
  for (auto _ : state) {
    // The trajectory is part of the cost: a search builds one per plan.
    const rig::NominalTrajectory traj(s.plan, s.timing, rig);
    benchmark::DoNotOptimize(rig::predict_plan_covariance(method, traj, q, opt).sigma[0]);
  }
}
// Args: method (0 systematic, 1 kalman), term set (0 core, 1 core+Ka2, 2 core+gsens,
// 3 core+Ka2+lever+tGA: the Kalman method only).
BENCHMARK(BM_PredictPaperPlan)
    ->Args({0, 0})
    ->Args({0, 1})
    ->Args({0, 2})
    ->Args({1, 0})
    ->Args({1, 1})
    ->Args({1, 2})
    ->Args({1, 3})
    ->Unit(benchmark::kMillisecond);

void BM_Design30min(benchmark::State& state) {
  const rig::sim::Scenario& s = paper();
  rig::DesignTable table;
  table.rig = rig::studies::scenario_nominal_rig(s);
  rig::DesignOptions opt;
  opt.budget_s = 1800;
  opt.method = state.range(0) ? rig::PlanMethod::kalman : rig::PlanMethod::systematic;
  opt.q = rig::studies::scenario_noise_densities(s);
  opt.threads = 2;
  const rig::NominalTrajectory paper_traj(rig::equal_interval_plan(), rig::PlanTiming{}, table.rig);
  opt.targets = rig::predict_systematic(paper_traj, opt.q).sigma;
  int evals = 0;
  for (auto _ : state) {
    const rig::DesignResult r = rig::design_plan(table, opt);
    evals = r.evaluations;
    benchmark::DoNotOptimize(r.objective);
  }
  state.counters["plans"] = evals;
}
BENCHMARK(BM_Design30min)->Arg(0)->Arg(1)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
