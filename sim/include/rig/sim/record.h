// Runs a scenario on the emulated turntable and IMU and hands the run to a
// sink: rig-run/1 files (FileRunSink) or memory (MemoryRunSink). See
// sim/README.md "Run sequence".
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>

#include "rig/proto/run_format.h"
#include "rig/sim/scenario.h"

namespace rig::sim {

/// Receives a run as it is produced, in time order per stream. A step is
/// handed over when its rotation is commanded (its four times are known then).
struct RunSink {
  virtual ~RunSink() = default;
  /// First call. info.gravity_given / earth_rate_given say whether run.json
  /// carries gravity / Earth rate.
  virtual void on_info(const RunInfo& info) = 0;
  virtual void on_imu(const ImuSample& s) = 0;
  /// One table.csv row: the turntable's readings (rad), sensor time t_s (s).
  virtual void on_table(double t_s, const Vec3& reported_angle_rad) = 0;
  virtual void on_step(const StepWindow& w) = 0;
  /// A static (noise) window of the plan, handed over when it opens.
  virtual void on_static(const StaticWindow&) {}
  /// Last call, after the final sample.
  virtual void on_end() {}
};

/// Writes a rig-run/1 directory through rig::RunWriter (streamed, bounded memory).
class FileRunSink : public RunSink {
 public:
  explicit FileRunSink(std::filesystem::path dir) : dir_(std::move(dir)) {}
  void on_info(const RunInfo& info) override;
  void on_imu(const ImuSample& s) override { writer_->append_imu(s); }
  void on_table(double t_s, const Vec3& a) override { writer_->append_table(t_s, a); }
  void on_step(const StepWindow& w) override { writer_->append_step(w); }
  void on_static(const StaticWindow& w) override { writer_->append_static(w); }
  void on_end() override { writer_->close(); }

 private:
  std::filesystem::path dir_;
  std::unique_ptr<RunWriter> writer_;
};

/// Keeps the run in a rig::Run as read_run() would return it (table angles
/// unwrapped). Reserve `expected_imu_samples` to avoid regrowth.
class MemoryRunSink : public RunSink {
 public:
  explicit MemoryRunSink(size_t expected_imu_samples = 0) { run.imu.reserve(expected_imu_samples); }
  void on_info(const RunInfo& info) override { run.info = info; }
  void on_imu(const ImuSample& s) override { run.imu.push_back(s); }
  void on_table(double t_s, const Vec3& a) override { run.table.push_back(TableSample{t_s, a}); }
  void on_step(const StepWindow& w) override { run.steps.push_back(w); }
  void on_static(const StaticWindow& w) override { run.static_windows.push_back(w); }
  void on_end() override { unwrap_table_angles(run.table); }
  Run run;
};

struct SimSummary {
  int64_t imu_samples = 0;
  int64_t table_rows = 0;
  int steps = 0;
  double duration_s = 0.0;  ///< time of the last IMU sample (s)
};

/// Runs scenario `s` (validated first) with random streams from `seed`:
/// for each plan position (rig::timed_plan: the plan's own windows over
/// s.timing), move there, wait in position and settled, hold still for its
/// static window (if any; on_static), align for its align_s (if it has
/// rotations); then per rotation: turn, wait in position and settled, dwell
/// for its dwell_s. Throws InputError for a bad scenario
/// or a command the turntable rejects; rethrows what the sink throws.
SimSummary simulate(const Scenario& s, uint64_t seed, RunSink& sink);

/// Number of IMU samples simulate() will produce (for reserving memory).
int64_t expected_imu_samples(const Scenario& s);

/// The truth as a rig-calibration/1 record: method "truth", the scenario's
/// 21 errors and its extended terms (`terms`: the groups with a non-zero
/// term), zero sigma.
Calibration truth_calibration(const Scenario& s);

}  // namespace rig::sim
