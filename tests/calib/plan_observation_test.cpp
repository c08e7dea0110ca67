// rigcal plan's Phi from the plan's nominal trajectory (no emulator) against
// the Phi of an error-free, noise-free emulated run (how rigcal plan got it
// before issue 13).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "rig/calib/plan_observation.h"
#include "rig/calib/systematic_solver.h"
#include "rig/sim/record.h"
#include "rig/sim/scenario.h"

using namespace rig;

namespace {

sim::Scenario ideal_paper() {
  sim::Scenario s = sim::paper_scenario();
  s.errors = ImuErrors{};
  s.noise = sim::ImuNoise{};
  s.stop_error_sigma_rad = 0;
  s.imu_rate_hz = 50;
  return s;
}

NominalRig nominal_rig_of(const sim::Scenario& s, const RunInfo& info) {
  NominalRig rig;
  rig.info = info;
  for (int a = 0; a < base::kNumAxes; ++a)
    rig.axes[a] =
        NominalAxis{s.axes[a].max_rate_radps, s.axes[a].max_accel_radps2, s.axes[a].soft_limited};
  return rig;
}

}  // namespace

// GIVEN the paper plan (16 steps, 300 s windows) on the paper rig
// WHEN Phi is computed from the nominal trajectory and from the emulator
// THEN the runs have the same windows and samples, and Phi agrees to
// numerical precision (each column to 1e-9 of its norm)
TEST(PlanObservation, NominalPhiEqualsTheEmulatedOneOnThePaperPlan) {
  const sim::Scenario s = ideal_paper();
  sim::MemoryRunSink sink(static_cast<size_t>(sim::expected_imu_samples(s)));
  sim::simulate(s, 1, sink);
  const rig::Run& emulated = sink.run;
  const NominalRig rig = nominal_rig_of(s, emulated.info);

  const rig::Run nominal = nominal_run(s.plan, s.timing, rig);
  ASSERT_EQ(nominal.steps.size(), emulated.steps.size());
  for (size_t i = 0; i < nominal.steps.size(); ++i) {
    EXPECT_NEAR(nominal.steps[i].align_start_s, emulated.steps[i].align_start_s, 1e-9) << i;
    EXPECT_NEAR(nominal.steps[i].rotate_start_s, emulated.steps[i].rotate_start_s, 1e-9) << i;
    EXPECT_NEAR(nominal.steps[i].rotate_end_s, emulated.steps[i].rotate_end_s, 1e-9) << i;
    EXPECT_NEAR(nominal.steps[i].dwell_end_s, emulated.steps[i].dwell_end_s, 1e-9) << i;
  }
  ASSERT_EQ(nominal.imu.size(), emulated.imu.size());
  double max_dtheta = 0, max_dv = 0;
  for (size_t k = 0; k < nominal.imu.size(); ++k) {
    max_dtheta = std::max(max_dtheta, (nominal.imu[k].dtheta_b - emulated.imu[k].dtheta_b).norm());
    max_dv = std::max(max_dv, (nominal.imu[k].dv_b - emulated.imu[k].dv_b).norm());
  }
  EXPECT_LT(max_dtheta, 1e-12);  // rad per sample; a sample turns up to 3.5e-4 rad
  EXPECT_LT(max_dv, 1e-11);      // m/s per sample of 0.196 m/s

  const auto steps = observe_steps(emulated, Compensator(), StepOptions{});
  Eigen::MatrixXd Phi_emulated;
  Eigen::VectorXd Y2;
  stack_observations(steps, Phi_emulated, Y2);
  const Eigen::MatrixXd Phi = plan_observation_matrix(s.plan, s.timing, rig);
  ASSERT_EQ(Phi.rows(), Phi_emulated.rows());
  ASSERT_EQ(Phi.cols(), kNumParams);
  double worst = 0;
  for (int j = 0; j < kNumParams; ++j) {
    const double rel = (Phi.col(j) - Phi_emulated.col(j)).norm() / Phi_emulated.col(j).norm();
    EXPECT_LT(rel, 1e-9) << kParamNames[j];
    worst = std::max(worst, rel);
  }
  std::printf(
      "nominal vs emulated Phi: worst column difference %.3g of its norm; samples "
      "%.3g rad, %.3g m/s\n",
      worst, max_dtheta, max_dv);
}

// GIVEN a plan whose rotation rate exceeds the table's limit
// THEN nominal_run refuses it naming the step and the limit
TEST(PlanObservation, RateAboveTheTableLimitIsRefused) {
  const sim::Scenario s = ideal_paper();
  NominalRig rig = nominal_rig_of(s, sim::run_info(s));
  rig.axes[base::Axis::outer].max_rate_radps = 0.5 * kDeg;
  try {
    nominal_run(s.plan, s.timing, rig);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("step 1: rate 1.000000 deg/s exceeds the table's 0.5"),
              std::string::npos)
        << e.what();
  }
}

// GIVEN a plan with its own windows (tests/data/timed-plan.toml: per-step
//       dwell, per-position align, a static window, a static-only
//       position) on the ideal paper rig
// WHEN nominal_run (rigcal plan) and the emulator run it
// THEN both have the plan's windows: the same steps and static windows,
//      the lengths the plan asks for, and the same number of samples
TEST(PlanObservation, NominalRunHonoursThePlansOwnWindows) {
  sim::Scenario s = ideal_paper();
  s.timing.rate_radps = 10 * kDeg;
  s.plan = read_plan_file(RIG_TEST_DATA_DIR "/timed-plan.toml");
  sim::MemoryRunSink sink;
  sim::simulate(s, 1, sink);
  const rig::Run nominal = nominal_run(s.plan, s.timing, nominal_rig_of(s, sink.run.info));
  ASSERT_EQ(nominal.steps.size(), 3u);
  ASSERT_EQ(sink.run.steps.size(), 3u);
  for (size_t k = 0; k < 3; ++k) {
    EXPECT_NEAR(nominal.steps[k].align_start_s, sink.run.steps[k].align_start_s, 1e-6) << k;
    EXPECT_NEAR(nominal.steps[k].rotate_start_s, sink.run.steps[k].rotate_start_s, 1e-6) << k;
    EXPECT_NEAR(nominal.steps[k].rotate_end_s, sink.run.steps[k].rotate_end_s, 1e-6) << k;
    EXPECT_NEAR(nominal.steps[k].dwell_end_s, sink.run.steps[k].dwell_end_s, 1e-6) << k;
  }
  const auto& st = nominal.steps;
  EXPECT_NEAR(st[0].rotate_start_s - st[0].align_start_s, 7.0, 1e-9);
  EXPECT_NEAR(st[0].dwell_end_s - st[0].rotate_end_s, 5.0, 1e-9);
  EXPECT_NEAR(st[1].dwell_end_s - st[1].rotate_end_s, s.timing.dwell_s, 1e-9);
  EXPECT_NEAR(st[2].rotate_start_s - st[2].align_start_s, 6.0, 1e-9);
  EXPECT_NEAR(st[2].dwell_end_s - st[2].rotate_end_s, 9.0, 1e-9);
  ASSERT_EQ(nominal.static_windows.size(), 2u);
  ASSERT_EQ(sink.run.static_windows.size(), 2u);
  for (size_t k = 0; k < 2; ++k) {
    EXPECT_NEAR(nominal.static_windows[k].start_s, sink.run.static_windows[k].start_s, 1e-6);
    EXPECT_NEAR(nominal.static_windows[k].end_s, sink.run.static_windows[k].end_s, 1e-6);
  }
  EXPECT_NEAR(nominal.static_windows[0].end_s - nominal.static_windows[0].start_s, 30.0, 1e-9);
  EXPECT_NEAR(nominal.static_windows[1].end_s - nominal.static_windows[1].start_s, 12.0, 1e-9);
  EXPECT_EQ(nominal.imu.size(), sink.run.imu.size());
}
