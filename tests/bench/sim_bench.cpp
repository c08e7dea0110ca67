// Emulator speed: samples/s of the physics alone (no output) and the full
// `rigsim record` path (paper run written to a temp dir).
#include <benchmark/benchmark.h>

#include <filesystem>

#include "rig/sim/record.h"

namespace {

/// Counts and discards everything: the emulator alone.
struct NullSink : rig::sim::RunSink {
  void on_info(const rig::RunInfo&) override {}
  void on_imu(const rig::ImuSample& s) override { benchmark::DoNotOptimize(s.dv_b[2]); }
  void on_table(double, const rig::Vec3&) override {}
  void on_step(const rig::StepWindow&) override {}
};

void BM_EmulatorPaperRun(benchmark::State& state) {
  const rig::sim::Scenario s = rig::sim::paper_scenario();
  int64_t n = 0;
  for (auto _ : state) {
    NullSink sink;
    n += rig::sim::simulate(s, 1, sink).imu_samples;
  }
  state.counters["samples/s"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_EmulatorPaperRun)->Unit(benchmark::kMillisecond);

void BM_EmulatorWhileMoving(benchmark::State& state) {
  // Only rotations (the Gauss-Legendre path): 16 x 90 deg, 1 s windows.
  rig::sim::Scenario s = rig::sim::paper_scenario();
  s.timing.align_s = s.timing.dwell_s = 1.0;
  int64_t n = 0;
  for (auto _ : state) {
    NullSink sink;
    n += rig::sim::simulate(s, 1, sink).imu_samples;
  }
  state.counters["samples/s"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_EmulatorWhileMoving)->Unit(benchmark::kMillisecond);

void BM_RecordPaperRunToDisk(benchmark::State& state) {
  const rig::sim::Scenario s = rig::sim::paper_scenario();
  const auto dir = std::filesystem::temp_directory_path() / "rig_sim_bench_run";
  int64_t n = 0;
  for (auto _ : state) {
    rig::sim::FileRunSink sink(dir);
    n += rig::sim::simulate(s, 1, sink).imu_samples;
  }
  std::filesystem::remove_all(dir);
  state.counters["samples/s"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RecordPaperRunToDisk)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
