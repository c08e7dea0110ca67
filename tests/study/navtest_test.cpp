// The static navigation test: exact for perfect sensors, and a true
// compensation navigates better than none.
#include <gtest/gtest.h>

#include "rig/sim/static_imu.h"
#include "rig/studies/navtest.h"
#include "study_test_util.h"

namespace rig {
namespace {

NavTestMax navigate(const sim::Scenario& s, const Compensator& comp, double hours,
                    std::vector<NavTestPoint>* series = nullptr) {
  sim::StaticImu imu(s, 7);
  NavTestConfig cfg;
  cfg.site = imu.site();
  cfg.C_bn_true = imu.C_bn_true();
  cfg.align_s = 60.0;
  StaticNavTest t(cfg, comp);
  const auto n = static_cast<int64_t>((cfg.align_s + hours * 3600.0) * s.imu_rate_hz);
  for (int64_t i = 0; i < n; ++i) t.add(imu.next());
  EXPECT_TRUE(t.navigating());
  EXPECT_NEAR(t.navigated_s(), hours * 3600.0, 1.0);
  if (series) *series = t.series();
  return t.max();
}

TEST(StaticNavTest, PerfectSensorsStayPut) {
  // GIVEN a resting IMU with no errors and no noise at the table's zero
  // WHEN aligned for 60 s and navigated for 2 h at 50 Hz
  // THEN attitude stays within 0.01 arcsec and velocity within 1e-4 m/s
  sim::Scenario s = study_test::short_scenario();
  s.errors = ImuErrors{};
  s.noise = sim::ImuNoise{};
  const NavTestMax m = navigate(s, Compensator(), 2.0);
  EXPECT_LT(m.att_x_rad / kArcsec, 0.01);
  EXPECT_LT(m.att_y_rad / kArcsec, 0.01);
  EXPECT_LT(m.att_z_rad / kArcsec, 0.01);
  EXPECT_LT(m.vel_h_mps, 1e-4);
}

TEST(StaticNavTest, TruthBeatsNoCompensation) {
  // GIVEN the paper's IMU errors and noise
  // WHEN navigated 2 h compensated with the truth, and with nothing
  // THEN the truth's errors are smaller on every measure
  const sim::Scenario s = study_test::short_scenario();
  const NavTestMax truth = navigate(s, Compensator(s.errors), 2.0);
  const NavTestMax none = navigate(s, Compensator(), 2.0);
  EXPECT_LT(truth.att_x_rad, none.att_x_rad);
  EXPECT_LT(truth.att_y_rad, none.att_y_rad);
  EXPECT_LT(truth.att_z_rad, none.att_z_rad);
  EXPECT_LT(truth.vel_h_mps, none.vel_h_mps);
  EXPECT_LT(truth.vel_h_mps, 0.1 * none.vel_h_mps);
}

TEST(StaticNavTest, SeriesIsDecimated) {
  // GIVEN a 1 h test WHEN recorded every 10 s THEN 361 points 10 s apart
  const sim::Scenario s = study_test::short_scenario();
  std::vector<NavTestPoint> series;
  navigate(s, Compensator(s.errors), 1.0, &series);
  ASSERT_GE(series.size(), 360u);
  ASSERT_LE(series.size(), 362u);
  EXPECT_NEAR(series[1].t_s - series[0].t_s, 10.0, 0.05);
  EXPECT_EQ(series[0].t_s, 0.0);
}

TEST(StaticNavTest, AttitudeErrorSign) {
  // GIVEN a computed attitude rotated by -1e-4 rad about Up from the truth
  // WHEN the error is taken THEN phi_z = +1e-4, as C = (I - [phi x]) C_true
  const Mat3 C_true = Rz(0.3) * Rx(0.1);
  const Mat3 C = Rz(-1e-4) * C_true;
  EXPECT_NEAR(attitude_error_n(C, C_true).z(), 1e-4, 1e-12);
}

}  // namespace
}  // namespace rig
