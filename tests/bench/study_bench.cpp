// Study speed: one Monte-Carlo run of the paper scenario (emulate in memory,
// solve by both methods on one thread: 100 runs on J jobs take about
// 100 / J times this), and the 24-h navigation test split into its parts
// (resting-IMU generation, navigation of one calibration) per simulated hour.
#include <benchmark/benchmark.h>

#include "rig/calib/noise_model.h"
#include "rig/calib/separated_solver.h"
#include "rig/calib/systematic_solver.h"
#include "rig/sim/static_imu.h"
#include "rig/studies/montecarlo.h"
#include "rig/studies/navtest.h"

namespace {

void BM_MonteCarloPaperRun(benchmark::State& state) {
  const rig::sim::Scenario s = rig::sim::paper_scenario();
  rig::studies::MonteCarloOptions opt;
  rig::sim::MemoryRunSink scratch(static_cast<size_t>(rig::sim::expected_imu_samples(s)) + 1000);
  uint64_t seed = 1;
  for (auto _ : state) {
    const auto r = rig::studies::run_monte_carlo_case(s, seed, 0, opt, scratch);
    benchmark::DoNotOptimize(r.sys_error[0]);
    ++seed;
  }
}
BENCHMARK(BM_MonteCarloPaperRun)->Unit(benchmark::kMillisecond)->Iterations(3);

// The parts of one Monte-Carlo run, to see where its time goes.
void BM_MonteCarloPart(benchmark::State& state) {
  const rig::sim::Scenario s = rig::sim::paper_scenario();
  rig::sim::MemoryRunSink run(static_cast<size_t>(rig::sim::expected_imu_samples(s)) + 1000);
  const int part = static_cast<int>(state.range(0));
  rig::sim::simulate(s, 1, run);
  const rig::SeparatedResult sep = rig::solve_separated(run.run);
  const rig::Compensator comp(sep.estimate);
  for (auto _ : state) {
    switch (part) {
      case 0:  // emulate
        run.run.imu.clear();
        run.run.table.clear();
        run.run.steps.clear();
        rig::sim::simulate(s, 1, run);
        break;
      case 1:  // separated solve
        benchmark::DoNotOptimize(rig::solve_separated(run.run).estimate.k[0]);
        break;
      case 2: {  // one systematic pass: observe the 16 steps
        const auto steps = rig::observe_steps(run.run, comp, {}, 1);
        benchmark::DoNotOptimize(steps[0].Phi(0, 0));
        break;
      }
      case 4: {  // a chord pass: align, navigate and fit only
        rig::StepOptions so;
        so.sensitivities = false;
        const auto steps = rig::observe_steps(run.run, comp, so, 1);
        benchmark::DoNotOptimize(steps[0].fit.Y2()[0]);
        break;
      }
      case 3: {  // one pass plus the noise model's Cov(Y2)
        const auto steps = rig::observe_steps(run.run, comp, {}, 1);
        const auto R = rig::y2_noise_covariance(steps, rig::estimate_noise_densities(steps));
        benchmark::DoNotOptimize(R(0, 0));
        break;
      }
    }
  }
  state.SetLabel(part == 0   ? "emulate"
                 : part == 1 ? "separated"
                 : part == 2 ? "observe 16 steps"
                 : part == 3 ? "observe + Cov(Y2)"
                             : "chord pass (fits only)");
}
BENCHMARK(BM_MonteCarloPart)->DenseRange(0, 4)->Unit(benchmark::kMillisecond)->Iterations(3);

constexpr int64_t kSamplesPerHour = 3600 * 200;

void BM_StaticImuHour(benchmark::State& state) {
  const rig::sim::Scenario s = rig::sim::paper_scenario();
  for (auto _ : state) {
    rig::sim::StaticImu imu(s, 1);
    double acc = 0;
    for (int64_t i = 0; i < kSamplesPerHour; ++i) acc += imu.next().dv_b[2];
    benchmark::DoNotOptimize(acc);
  }
  state.counters["samples/s"] = benchmark::Counter(
      static_cast<double>(kSamplesPerHour * state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_StaticImuHour)->Unit(benchmark::kMillisecond);

void BM_NavTestHourPerCalibration(benchmark::State& state) {
  // Navigation alone: samples generated once, outside the timing.
  const rig::sim::Scenario s = rig::sim::paper_scenario();
  rig::sim::StaticImu imu(s, 1);
  std::vector<rig::ImuSample> samples(static_cast<size_t>(kSamplesPerHour));
  for (auto& x : samples) x = imu.next();
  rig::NavTestConfig cfg;
  cfg.site = imu.site();
  cfg.C_bn_true = imu.C_bn_true();
  cfg.align_s = 300.0;
  for (auto _ : state) {
    rig::StaticNavTest t(cfg, rig::Compensator(s.errors));
    for (const auto& x : samples) t.add(x);
    benchmark::DoNotOptimize(t.max().vel_h_mps);
  }
  state.counters["samples/s"] = benchmark::Counter(
      static_cast<double>(kSamplesPerHour * state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_NavTestHourPerCalibration)->Unit(benchmark::kMillisecond);

}  // namespace
BENCHMARK_MAIN();
