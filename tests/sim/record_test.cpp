// Whole runs: the rig-run/1 files as other tools read them back.
#include <gtest/gtest.h>

#include <cmath>

#include "rig/proto/run_format.h"
#include "rig/sim/record.h"
#include "sim_test_util.h"

namespace rig::sim {
namespace {

using testing::short_paper_scenario;
using testing::slurp;
using testing::temp_dir;

class RecordedRun : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::filesystem::path(temp_dir("run"));
    FileRunSink sink(*dir_ / "run");
    summary_ = simulate(short_paper_scenario(), 1, sink);
    run_ = new rig::Run(read_run(*dir_ / "run"));
  }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(*dir_);
    delete run_;
    delete dir_;
  }
  static std::filesystem::path* dir_;
  static rig::Run* run_;
  static SimSummary summary_;
};
std::filesystem::path* RecordedRun::dir_ = nullptr;
rig::Run* RecordedRun::run_ = nullptr;
SimSummary RecordedRun::summary_;

TEST_F(RecordedRun, ReadsBackWithRigReadRun) {
  const rig::Run& r = *run_;
  EXPECT_EQ(r.info.geometry, Geometry::horizontal);
  EXPECT_DOUBLE_EQ(r.info.imu_rate_hz, 50.0);
  EXPECT_TRUE(r.info.gravity_given);
  EXPECT_DOUBLE_EQ(r.info.site.gravity_mps2, 9.8);
  EXPECT_NEAR(r.info.site.earth_rate_radps, 15.04107 * kDegPerHour, 1e-18);
  ASSERT_EQ(r.steps.size(), 16u);
  EXPECT_EQ(static_cast<int64_t>(r.imu.size()), summary_.imu_samples);
  EXPECT_EQ(static_cast<int64_t>(r.table.size()), summary_.table_rows);
  EXPECT_EQ(summary_.imu_samples, expected_imu_samples(short_paper_scenario()));
  // Sample times are exactly k / rate; the first interval starts at 0.
  for (size_t k = 0; k < r.imu.size(); k += 997)
    EXPECT_EQ(r.imu[k].t_s, static_cast<double>(k + 1) / 50.0);
  EXPECT_EQ(r.table.front().t_s, 0.0);
  EXPECT_DOUBLE_EQ(r.table[1].t_s - r.table[0].t_s, 0.1);
  EXPECT_GE(r.imu.back().t_s, r.steps.back().dwell_end_s);
}

TEST_F(RecordedRun, StepsFollowThePlanSequence) {
  const auto& st = run_->steps;
  for (size_t k = 0; k < st.size(); ++k) {
    EXPECT_EQ(st[k].step, static_cast<int>(k + 1));
    EXPECT_LT(st[k].align_start_s, st[k].rotate_start_s);
    EXPECT_LT(st[k].rotate_start_s, st[k].rotate_end_s);
    EXPECT_NEAR(st[k].dwell_end_s - st[k].rotate_end_s, 20.0, 1e-9);
    if (k % 4 == 0) {
      EXPECT_NEAR(st[k].rotate_start_s - st[k].align_start_s, 20.0, 1e-9);  // static align
      if (k > 0) {
        EXPECT_GT(st[k].align_start_s, st[k - 1].dwell_end_s);  // a move in between
      }
    } else {
      EXPECT_EQ(st[k].align_start_s, st[k - 1].rotate_end_s);  // previous dwell
      EXPECT_EQ(st[k].rotate_start_s, st[k - 1].dwell_end_s);
    }
    // 90 deg at 10 deg/s, 5 deg/s^2, then 1 s settle.
    EXPECT_NEAR(st[k].rotate_end_s - st[k].rotate_start_s, 9.0 + 2.0 + 1.0, 1e-9);
  }
}

TEST_F(RecordedRun, TableReadsTable1AndQuarterTurnsDuringDwells) {
  const auto& st = run_->steps;
  const double alpha[4] = {215.2644, 144.7356, 215.2644, 144.7356};
  const double beta[4] = {225, 315, 45, 135};
  for (size_t k = 0; k < st.size(); ++k) {
    for (const TableSample& s : run_->table) {
      if (s.t_s < st[k].rotate_end_s || s.t_s > st[k].dwell_end_s) continue;
      const Vec3 d = s.angle_rad / kDeg;
      EXPECT_NEAR(std::remainder(d[0] - 90.0 * (k % 4 + 1), 360.0), 0.0, 1e-9);
      EXPECT_NEAR(std::remainder(d[1] - alpha[k / 4], 360.0), 0.0, 1e-9);
      EXPECT_NEAR(std::remainder(d[2] - beta[k / 4], 360.0), 0.0, 1e-9);
    }
  }
}

TEST(Record, WindowsAreStationaryExceptDuringRotations) {
  // GIVEN an error- and noise-free run WHEN the samples are classified by step
  // window THEN inside align and dwell windows every sample is the static one
  // (no motion), and each rotation window holds motion
  Scenario s = short_paper_scenario();
  s.noise = ImuNoise{};
  s.errors = ImuErrors{};
  MemoryRunSink sink;
  simulate(s, 3, sink);
  const rig::Run& r = sink.run;
  const double dt = 1.0 / s.imu_rate_hz;
  auto check_static = [&](double a, double b, const char* what, int step) {
    const ImuSample* first = nullptr;
    int n = 0;
    for (const ImuSample& x : r.imu) {
      if (x.t_s - dt < a || x.t_s > b) continue;
      if (!first) first = &x;
      EXPECT_LT((x.dtheta_b - first->dtheta_b).norm(), 1e-18) << what << " step " << step;
      EXPECT_LT((x.dv_b - first->dv_b).norm(), 1e-15) << what << " step " << step;
      // Only Earth rate is left.
      EXPECT_LT(x.dtheta_b.norm(), 1.01 * s.site.earth_rate_radps * dt);
      ++n;
    }
    EXPECT_GT(n, 950) << what << " step " << step;
  };
  for (const StepWindow& w : r.steps) {
    check_static(w.rotate_end_s, w.dwell_end_s, "dwell", w.step);
    check_static(w.align_start_s, w.rotate_start_s, "align", w.step);
    double max_rate = 0;
    for (const ImuSample& x : r.imu)
      if (x.t_s - dt >= w.rotate_start_s && x.t_s <= w.rotate_end_s)
        max_rate = std::max(max_rate, x.dtheta_b.norm() / dt);
    EXPECT_NEAR(max_rate, 10 * kDeg, 1e-3 * kDeg) << w.step;
  }
}

TEST(Record, SameSeedGivesIdenticalFilesAndAnotherSeedDiffers) {
  Scenario s = short_paper_scenario();
  s.timing.align_s = s.timing.dwell_s = 5.0;
  s.imu_rate_hz = 50.0;
  const auto dir = temp_dir("seed");
  for (const char* name : {"a", "b"}) {
    FileRunSink sink(dir / name);
    simulate(s, 7, sink);
  }
  FileRunSink sink(dir / "c");
  simulate(s, 8, sink);
  for (const char* f : {"run.json", "imu.csv", "table.csv", "steps.csv"})
    EXPECT_EQ(slurp(dir / "a" / f), slurp(dir / "b" / f)) << f;
  EXPECT_NE(slurp(dir / "a" / "imu.csv"), slurp(dir / "c" / "imu.csv"));
  std::filesystem::remove_all(dir);
}

TEST(Record, MemorySinkHoldsWhatTheFilesHold) {
  Scenario s = short_paper_scenario();
  s.timing.align_s = s.timing.dwell_s = 5.0;
  s.imu_rate_hz = 50.0;
  s.wrap_angles = true;
  const auto dir = temp_dir("mem");
  FileRunSink fs(dir / "run");
  simulate(s, 2, fs);
  MemoryRunSink ms;
  simulate(s, 2, ms);
  const rig::Run f = read_run(dir / "run");
  ASSERT_EQ(f.imu.size(), ms.run.imu.size());
  for (size_t i = 0; i < f.imu.size(); ++i) {
    ASSERT_EQ(f.imu[i].t_s, ms.run.imu[i].t_s);
    ASSERT_EQ(f.imu[i].dtheta_b, ms.run.imu[i].dtheta_b);
    ASSERT_EQ(f.imu[i].dv_b, ms.run.imu[i].dv_b);
  }
  ASSERT_EQ(f.table.size(), ms.run.table.size());
  for (size_t i = 0; i < f.table.size(); ++i)
    EXPECT_LT((f.table[i].angle_rad - ms.run.table[i].angle_rad).norm(), 1e-12);
  ASSERT_EQ(f.steps.size(), ms.run.steps.size());
  // Wrapped on disk, continuous after reading: the outer axis ends at 4 x 360.
  const std::string table = slurp(dir / "run" / "table.csv");
  EXPECT_EQ(table.find(",1440"), std::string::npos);
  EXPECT_NEAR(f.table.back().angle_rad[0] / kDeg, 4 * 360.0, 1e-6);
  std::filesystem::remove_all(dir);
}

TEST(Record, TruthCalibrationIsTheScenarioErrorsWithZeroSigma) {
  const Calibration c = truth_calibration(paper_scenario());
  EXPECT_EQ(c.method, "truth");
  EXPECT_EQ(c.parameters.k, paper_preset_errors().k);
  EXPECT_TRUE(c.sigma.isZero());
}

}  // namespace
}  // namespace rig::sim
