// Kalman estimator speed and memory on the 1.5 M-sample paper run (200 Hz,
// 300-s windows, 16 steps): all feedback passes from zero and from the
// separated estimate (what rigcal montecarlo does), for the core,
// core+Ka2, core+Ka2+lever+tGA and all 40 terms; one pass, and the
// Cramer-Rao bound. Target (issue 14): all passes under 3 s and 400 MB.
// The counters report the passes and the peak RSS of the process (the run itself is 56 bytes a
// sample, 84 MB; the filter keeps no per-sample state).
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include "rig/calib/kalman_solver.h"
#include "rig/calib/separated_solver.h"
#include "rig/sim/record.h"
#include "rig/studies/cramer_rao_scenario.h"

namespace {

const rig::Run& paper_run() {
  static const rig::Run run = [] {
    const rig::sim::Scenario s = rig::sim::paper_scenario();
    rig::sim::MemoryRunSink sink(static_cast<size_t>(rig::sim::expected_imu_samples(s)) + 1000);
    rig::sim::simulate(s, 1, sink);
    return std::move(sink.run);
  }();
  return run;
}

double peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

/// Arg 0: from zero; 1: from the separated estimate. Arg 1: the term set,
/// 0 = core (the 27-state filter), 1 = core+Ka2 (30 states), 2 =
/// core+Ka2+lever+tGA (37), 3 = all (46); beyond the core the samples are
/// compensated as a stream into a copy of the run each pass.
void BM_KalmanSolvePaperRun(benchmark::State& state) {
  const rig::Run& run = paper_run();
  rig::KalmanSolveOptions opt;
  opt.threads = 1;
  if (state.range(0) == 1) opt.initial = rig::solve_separated(run).estimate;
  static const char* const kSets[] = {"core", "core+Ka2", "core+Ka2+lever+tGA", "all"};
  opt.terms = rig::TermSet::parse(kSets[state.range(1)]);
  state.SetLabel(opt.terms.str());
  int passes = 0;
  bool converged = false;
  for (auto _ : state) {
    const rig::KalmanResult r = rig::solve_kalman(run, opt);
    benchmark::DoNotOptimize(r.estimate.k[0]);
    passes = r.iterations;
    converged = r.converged;
  }
  state.counters["samples"] = static_cast<double>(run.imu.size());
  state.counters["passes"] = passes;
  state.counters["converged"] = converged ? 1 : 0;
  state.counters["peak_rss_MB"] = peak_rss_mb();
}
// Run one case per process (--benchmark_filter) for its own peak RSS: the
// counter is the process's high-water mark, the run's 84 MB included.
BENCHMARK(BM_KalmanSolvePaperRun)
    ->ArgsProduct({{0, 1}, {0, 1, 2, 3}})
    ->ArgNames({"start", "terms"})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2)
    ->MeasureProcessCPUTime()
    ->UseRealTime();

void BM_KalmanOnePass(benchmark::State& state) {
  const rig::Run& run = paper_run();
  const rig::Compensator comp(rig::solve_separated(run).estimate);
  const rig::NoiseDensities q =
      rig::one_second_average_densities(10 * rig::kMicroG, 0.01 * rig::kDegPerHour);
  for (auto _ : state) {
    rig::KalmanPassOptions po;
    po.innovation_test = false;  // the filter alone
    const rig::KalmanPass p = rig::kalman_pass(run, comp, q, rig::kalman_default_prior_sigma(), po);
    benchmark::DoNotOptimize(p.dk[0]);
  }
}
BENCHMARK(BM_KalmanOnePass)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_CramerRaoPaperPlan(benchmark::State& state) {
  const rig::sim::Scenario s = rig::sim::paper_scenario();
  for (auto _ : state)
    benchmark::DoNotOptimize(rig::studies::scenario_cramer_rao_bound(s).sigma[0]);
}
BENCHMARK(BM_CramerRaoPaperPlan)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
