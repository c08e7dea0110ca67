// Trapezoidal profiles and the emulated turntable's flags and imperfections.
#include <gtest/gtest.h>

#include <cmath>

#include "rig/base/motion_profile.h"
#include "rig/sim/turntable.h"

namespace rig::sim {
namespace {

/// Checks continuity of angle and rate at every breakpoint, the limits, and
/// the final state at rest on target.
void expect_valid_move(const PlannedProfile& p, double target, double vmax, double amax) {
  ASSERT_GE(p.count, 1);
  for (int i = 0; i + 1 < p.count; ++i) {
    const MotionSegment& a = p.seg[i];
    const MotionSegment& b = p.seg[i + 1];
    EXPECT_LT(a.t0_s, b.t0_s);
    EXPECT_NEAR(a.nominal_angle(b.t0_s), b.angle0_rad, 1e-12);
    EXPECT_NEAR(a.nominal_rate(b.t0_s), b.rate0_radps, 1e-12);
    EXPECT_LE(std::fabs(a.accel_radps2), amax * (1 + 1e-12));
    EXPECT_LE(std::fabs(b.rate0_radps), vmax * (1 + 1e-12));
  }
  const MotionSegment& last = p.seg[p.count - 1];
  EXPECT_EQ(last.angle0_rad, target);
  EXPECT_EQ(last.rate0_radps, 0.0);
  EXPECT_EQ(last.accel_radps2, 0.0);
  EXPECT_DOUBLE_EQ(last.t0_s, p.end_s);
}

TEST(MotionProfile, TrapezoidFromRestTakesDistanceOverRatePlusRateOverAccel) {
  // GIVEN a 90 deg move at 1 deg/s, 5 deg/s^2 WHEN planned THEN it lasts 90 + 0.2 s
  const PlannedProfile p = plan_move(10.0, 0.0, 0.0, 90 * kDeg, 1 * kDeg, 5 * kDeg);
  expect_valid_move(p, 90 * kDeg, 1 * kDeg, 5 * kDeg);
  EXPECT_EQ(p.count, 4);
  EXPECT_NEAR(p.end_s - 10.0, 90.2, 1e-9);
}

TEST(MotionProfile, ShortMoveIsATriangle) {
  const PlannedProfile p = plan_move(0.0, 1.0, 0.0, 1.0 - 0.01, 1.0, 2.0);
  expect_valid_move(p, 0.99, 1.0, 2.0);
  EXPECT_EQ(p.count, 3);
  EXPECT_NEAR(p.end_s, 2 * std::sqrt(0.01 / 2.0), 1e-12);
}

TEST(MotionProfile, MoveWhileTurningTheOtherWayReversesSmoothly) {
  const PlannedProfile p = plan_move(0.0, 0.0, -0.5, 1.0, 0.8, 1.0);
  expect_valid_move(p, 1.0, 0.8, 1.0);
  // Overshooting stop target: rate0 large toward target.
  const PlannedProfile q = plan_move(0.0, 0.0, 1.0, 0.1, 1.0, 1.0);
  expect_valid_move(q, 0.1, 1.0, 1.0);
}

TEST(MotionProfile, RateProfileReachesTheRate) {
  const PlannedProfile p = plan_rate(1.0, 0.5, 0.0, -2.0, 4.0);
  ASSERT_EQ(p.count, 2);
  EXPECT_DOUBLE_EQ(p.end_s, 1.5);
  EXPECT_NEAR(p.seg[0].nominal_angle(1.5), p.seg[1].angle0_rad, 1e-15);
  EXPECT_EQ(p.seg[1].rate0_radps, -2.0);
}

TurntableConfig test_config() {
  TurntableConfig c;
  c.stop_error_sigma_rad = 1.0 * kArcsec;
  return c;
}

TEST(Turntable, ReadingShowsTheCommandWhileTheTruthCarriesTheStopError) {
  // GIVEN 200 stops WHEN each axis is commanded to 12.3456 deg and back THEN the
  // reading is the commanded angle to one LSB and true - commanded has sigma ~1 arcsec
  Turntable t(test_config(), 7);
  double sum2 = 0;
  int n = 0;
  for (int i = 0; i < 200; ++i) {
    const double target = (i % 2 ? 12.3456 : -3.0) * kDeg;
    ASSERT_EQ(t.command_position(Axis::middle, target), CommandStatus::ok);
    const double t_in = t.in_position_time(Axis::middle);
    t.advance_to(t_in - 1e-6);
    EXPECT_FALSE(t.status(Axis::middle).in_position);
    t.advance_to(t_in);
    const AxisStatus st = t.status(Axis::middle);
    EXPECT_TRUE(st.in_position);
    EXPECT_FALSE(st.moving);
    EXPECT_NEAR(st.reported_rad, target, 0.5e-4 * kDeg + 1e-15);
    const double err = t.true_angles(t.now())[Axis::middle] - target;
    sum2 += err * err;
    ++n;
  }
  const double sigma = std::sqrt(sum2 / n);
  EXPECT_GT(sigma, 0.8 * kArcsec);
  EXPECT_LT(sigma, 1.2 * kArcsec);
}

TEST(Turntable, OffsetMovesLinearlyDuringAMoveSoTheTrueAngleIsContinuous) {
  Turntable t(test_config(), 3);
  const double a0 = t.true_angles(0.0)[Axis::outer];
  t.command_position(Axis::outer, 90 * kDeg, 10 * kDeg, 5 * kDeg);
  const double end = t.in_position_time(Axis::outer);
  EXPECT_NEAR(t.true_angles(0.0)[Axis::outer], a0, 1e-15);
  double prev = t.true_angles(0.0)[Axis::outer];
  for (double s = 0.01; s < end; s += 0.01) {
    const double a = t.true_angles(s)[Axis::outer];
    EXPECT_LT(std::fabs(a - prev), 10.1 * kDeg * 0.01);
    prev = a;
  }
}

TEST(Turntable, RateModeRaisesAtRateAndWrapsTheReading) {
  TurntableConfig c = test_config();
  c.wrap_reported = true;
  Turntable t(c, 1);
  ASSERT_EQ(t.command_rate(Axis::outer, 10 * kDeg), CommandStatus::ok);
  t.advance_to(0.5);
  EXPECT_FALSE(t.status(Axis::outer).at_rate);
  EXPECT_TRUE(t.status(Axis::outer).moving);
  t.advance_to(100.0);
  const AxisStatus st = t.status(Axis::outer);
  EXPECT_TRUE(st.at_rate);
  EXPECT_GE(st.reported_rad, 0.0);
  EXPECT_LT(st.reported_rad, 2 * kPi);
  EXPECT_NEAR(t.true_rates(100.0)[Axis::outer], 10 * kDeg, 1e-15);
}

TEST(Turntable, SoftLimitRejectsTargetsAndStopsRateModeAtTheLimit) {
  TurntableConfig c = test_config();
  c.axes[Axis::inner].soft_limited = true;
  c.axes[Axis::inner].min_angle_rad = -30 * kDeg;
  c.axes[Axis::inner].max_angle_rad = 30 * kDeg;
  Turntable t(c, 1);
  EXPECT_EQ(t.command_position(Axis::inner, 40 * kDeg), CommandStatus::rejected_limit);
  ASSERT_EQ(t.command_rate(Axis::inner, 5 * kDeg), CommandStatus::ok);
  t.advance_to(100.0);
  const AxisStatus st = t.status(Axis::inner);
  EXPECT_TRUE(st.fault);
  EXPECT_EQ(st.fault_code, kFaultSoftLimit);
  EXPECT_FALSE(st.moving);
  EXPECT_NEAR(st.reported_rad, 30 * kDeg, 1e-4 * kDeg);
  EXPECT_EQ(t.command_position(Axis::inner, 0.0), CommandStatus::rejected_fault);
}

TEST(Turntable, StuckAxisAcceptsCommandsButNeverArrives) {
  Turntable t(test_config(), 1);
  t.stick(Axis::middle);
  EXPECT_EQ(t.command_position(Axis::middle, 45 * kDeg), CommandStatus::ok);
  t.advance_to(1000.0);
  const AxisStatus st = t.status(Axis::middle);
  EXPECT_FALSE(st.in_position);
  EXPECT_TRUE(st.stuck);
  EXPECT_NEAR(st.reported_rad, 0.0, 1e-12);
  EXPECT_TRUE(std::isinf(t.in_position_time(Axis::middle)));
}

TEST(Turntable, EstopBrakesEveryAxisAtMaxAccelAndFaults) {
  Turntable t(test_config(), 1);
  t.command_rate(Axis::outer, 20 * kDeg);
  t.command_position(Axis::middle, 170 * kDeg);
  t.advance_to(3.0);
  t.estop();
  for (int a = 0; a < kNumAxes; ++a) EXPECT_EQ(t.status(a).fault_code, kFaultEstop);
  EXPECT_EQ(t.command_position(Axis::outer, 0.0), CommandStatus::rejected_fault);
  // 20 deg/s at 10 deg/s^2 stops within 2 s.
  t.advance_to(5.0 + 1e-9);
  for (int a = 0; a < kNumAxes; ++a) EXPECT_FALSE(t.status(a).moving) << a;
  t.reset_estop();
  EXPECT_EQ(t.command_position(Axis::outer, 0.0), CommandStatus::ok);
}

TEST(Turntable, InjectedFaultBrakesAndRejectsUntilCleared) {
  Turntable t(test_config(), 1);
  t.command_position(Axis::inner, 90 * kDeg);
  t.advance_to(1.0);
  t.inject_fault(Axis::inner, 42);
  EXPECT_EQ(t.status(Axis::inner).fault_code, 42);
  EXPECT_EQ(t.command_position(Axis::inner, 0.0), CommandStatus::rejected_fault);
  t.clear_fault(Axis::inner);
  EXPECT_EQ(t.command_position(Axis::inner, 0.0), CommandStatus::ok);
}

}  // namespace
}  // namespace rig::sim
