// What the full-plan hardware-in-loop tests share (they link rig_calib): a
// run's final outcome, every calibrated term against the emulator's truth,
// the 16-step plan through rigctl.
#pragma once

#include <chrono>
#include <sstream>
#include <thread>

#include "canopen_rig.h"  // newest_run_id
#include "rig/proto/run_format.h"

namespace rig::daemon::test {

/// The newest run's directory under `runs`, once its solve has written
/// calibration.json (polled every 20 ms, at most `polls` times; returned
/// either way, the caller checks what it needs).
inline fs::path newest_run_after_solve(const fs::path& runs, int polls = 300) {
  const fs::path dir = runs / newest_run_id(runs);
  for (int i = 0; i < polls && !fs::exists(dir / "calibration.json"); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  return dir;
}

/// Expects every calibrated term within `max_z` sigma of the truth; returns
/// the worst |z| and, in `terms`, each term's z ("dKax 0.63 ...").
inline double expect_terms_within_sigma(const Calibration& cal, const Calibration& truth,
                                        double max_z, std::string* terms = nullptr) {
  double worst_z = 0;
  std::ostringstream o;
  o.precision(2);
  for (int i = 0; i < kNumParams; ++i) {
    const double z = (cal.parameters.k[i] - truth.parameters.k[i]) / cal.sigma[i];
    worst_z = std::max(worst_z, std::abs(z));
    o << (i ? " " : "") << kParamNames[i] << ' ' << std::fixed << z;
    EXPECT_LT(std::abs(z), max_z) << kParamNames[i] << " est " << cal.parameters.k[i] << " truth "
                                  << truth.parameters.k[i] << " sigma " << cal.sigma[i];
  }
  if (terms) *terms = o.str();
  return worst_z;
}

struct FullPlanResult {
  double wall_s = 0;   ///< from `rigctl start` to the end of `rigctl watch`
  double worst_z = 0;  ///< worst |estimate - truth| / sigma over the terms
  std::string terms;   ///< each term's z
};
/// With rig and rigd ready: runs the 16-step plan (`rigctl start`, `rigctl
/// watch`) and expects it completed without gaps, 16 steps recorded and
/// every term of the calibration within 4.5 sigma of the emulator's truth.
inline FullPlanResult run_full_plan_within_sigma(RigFixture& rig, std::chrono::seconds limit) {
  FullPlanResult r;
  const auto t0 = std::chrono::steady_clock::now();
  auto [rc, out] = rig.rigctl({"start"});
  EXPECT_EQ(rc, 0) << out;
  if (rc != 0) return r;
  std::tie(rc, out) = rig.rigctl({"watch"}, limit);
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(rc, 0) << out << rig.rigd->output();
  if (rc != 0) return r;
  EXPECT_NE(out.find("step 16/16"), std::string::npos) << out;
  EXPECT_NE(out.find("completed"), std::string::npos) << out;
  const fs::path dir = newest_run_after_solve(rig.runs());
  const rig::Run rec = read_run(dir);
  EXPECT_EQ(rec.steps.size(), 16u);
  EXPECT_GT(rec.table.size(), 100u);
  const Calibration cal = read_calibration(dir / "calibration.json");
  const Calibration truth = read_calibration(rig.dir / "truth.json");
  EXPECT_TRUE(cal.has_sigma);
  if (!cal.has_sigma) return r;
  r.worst_z = expect_terms_within_sigma(cal, truth, 4.5, &r.terms);
  const json oc = json::parse(slurp(dir / "outcome.json"));
  EXPECT_EQ(oc["state"], "completed");
  EXPECT_EQ(oc["stream"]["gaps"], 0);
  return r;
}

/// `rigcal solve DIR --from-candump DIR/bus.log` on a run recorded with
/// capture = true: expects it to give the run's live calibration, every
/// parameter and sigma bit for bit.
inline void expect_capture_replays_bit_for_bit(RigFixture& rig, const fs::path& dir) {
  const fs::path replayed = rig.dir / "replayed.json";
  auto [rc, out] = run({bin("rigcal"), "solve", dir.string(), "--from-candump",
                        (dir / "bus.log").string(), "-o", replayed.string()},
                       rig.dir, std::chrono::seconds(120));
  ASSERT_EQ(rc, 0) << out;
  const Calibration live = read_calibration(dir / "calibration.json");
  const Calibration again = read_calibration(replayed);
  for (int i = 0; i < kNumParams; ++i) {
    EXPECT_EQ(live.parameters.k[i], again.parameters.k[i]) << kParamNames[i];
    EXPECT_EQ(live.sigma[i], again.sigma[i]) << kParamNames[i];
  }
  // The status flags: imu_status.csv as rigd wrote it = those of the capture.
  const rig::Run recorded = read_run(dir);
  const rig::Run decoded = read_run_from_capture(dir, dir / "bus.log");
  EXPECT_EQ(recorded.imu_status_from, "imu_status.csv");
  EXPECT_EQ(decoded.imu_status_from, "bus.log");
  ASSERT_EQ(recorded.imu_status.size(), decoded.imu_status.size());
  for (size_t i = 0; i < recorded.imu_status.size(); ++i) {
    EXPECT_EQ(recorded.imu_status[i].start_s, decoded.imu_status[i].start_s) << i;
    EXPECT_EQ(recorded.imu_status[i].end_s, decoded.imu_status[i].end_s) << i;
    EXPECT_EQ(recorded.imu_status[i].status, decoded.imu_status[i].status) << i;
    EXPECT_EQ(recorded.imu_status[i].samples, decoded.imu_status[i].samples) << i;
  }
}

}  // namespace rig::daemon::test
