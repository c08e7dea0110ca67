// Study speed: one Monte-Carlo run of the paper scenario (emulate in memory,
// solve by both methods on one thread: 100 runs on J jobs take about
// 100 / J times this), and the 24-h navigation test split into its parts
// (resting-IMU generation, navigation of one calibration) per simulated hour.
#include <benchmark/benchmark.h>

#include "rig/calib/navtest.h"
#include "rig/sim/montecarlo.h"
#include "rig/sim/static_imu.h"

namespace {

void BM_MonteCarloPaperRun(benchmark::State& state) {
  const rig::sim::Scenario s = rig::sim::paper_scenario();
  rig::sim::MonteCarloOptions opt;
  rig::sim::MemoryRunSink scratch(static_cast<size_t>(rig::sim::expected_imu_samples(s)) + 1000);
  uint64_t seed = 1;
  for (auto _ : state) {
    const auto r = rig::sim::run_monte_carlo_case(s, seed, 0, opt, scratch);
    benchmark::DoNotOptimize(r.sys_error[0]);
    ++seed;
  }
}
BENCHMARK(BM_MonteCarloPaperRun)->Unit(benchmark::kMillisecond)->Iterations(3);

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
