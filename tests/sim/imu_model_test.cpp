// The IMU output model: error model round trip, noise level (Allan
// deviation at 1 s), quantisation with carried remainder, determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "rig/base/imu_errors.h"
#include "rig/sim/imu_model.h"
#include "rig/sim/record.h"
#include "rig/sim/scenario.h"
#include "sim_test_util.h"

namespace rig::sim {
namespace {

TEST(ImuModel, CompensatingWithTheTruthRecoversTheErrorFreeIncrements) {
  // GIVEN the paper's errors, no noise WHEN random increments are measured and
  // compensated with rig::Compensator(truth) THEN the true increments come back
  const ImuErrors e = paper_preset_errors();
  ImuModel imu(e, ImuNoise{}, 1);
  const Compensator comp(e);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  const double dt = 0.005;
  for (int i = 0; i < 1000; ++i) {
    const Vec3 th(n(rng) * 1e-4, n(rng) * 1e-4, n(rng) * 1e-4);
    const Vec3 dv(n(rng) * 0.05, n(rng) * 0.05, n(rng) * 0.05);
    Vec3 mth = th, mdv = dv;
    imu.measure(dt, mth, mdv);
    EXPECT_LT((comp.dtheta(mth, dt) - th).norm(), 1e-18);
    EXPECT_LT((comp.dv(mdv, dt) - dv).norm(), 1e-16);
  }
}

TEST(ImuModel, CompensatedEmulatorOutputEqualsTheErrorFreeRun) {
  // GIVEN the short paper run without noise, once with the Table 2 errors and
  // once error-free (same seed, so the same table stop errors)
  // WHEN the first is compensated with the truth THEN it equals the second
  Scenario s = testing::short_paper_scenario();
  s.timing.align_s = s.timing.dwell_s = 5.0;
  s.noise = ImuNoise{};
  Scenario clean = s;
  clean.errors = ImuErrors{};
  MemoryRunSink with, without;
  simulate(s, 5, with);
  simulate(clean, 5, without);
  ASSERT_EQ(with.run.imu.size(), without.run.imu.size());
  const Compensator comp(s.errors);
  const double dt = 1.0 / s.imu_rate_hz;
  double max_th = 0, max_dv = 0;
  for (size_t i = 0; i < with.run.imu.size(); ++i) {
    max_th = std::max(
        max_th, (comp.dtheta(with.run.imu[i].dtheta_b, dt) - without.run.imu[i].dtheta_b).norm());
    max_dv = std::max(max_dv, (comp.dv(with.run.imu[i].dv_b, dt) - without.run.imu[i].dv_b).norm());
  }
  EXPECT_LT(max_th, 1e-17);
  EXPECT_LT(max_dv, 1e-15);
}

/// Allan deviation at tau = 1 s of a white rate sequence given as increments.
double adev_1s(const std::vector<double>& inc, int per_second) {
  std::vector<double> avg;
  for (size_t i = 0; i + per_second <= inc.size(); i += per_second) {
    double s = 0;
    for (int k = 0; k < per_second; ++k) s += inc[i + k];
    avg.push_back(s / 1.0);  // mean rate over 1 s
  }
  double acc = 0;
  for (size_t i = 1; i < avg.size(); ++i) acc += (avg[i] - avg[i - 1]) * (avg[i] - avg[i - 1]);
  return std::sqrt(0.5 * acc / static_cast<double>(avg.size() - 1));
}

TEST(ImuModel, AllanDeviationAtOneSecondIsTheConfiguredNoise) {
  // GIVEN 10 ug and 0.01 deg/h (1-s averages) at 50 Hz WHEN 2000 s of static
  // increments are measured THEN the Allan deviation at 1 s is within 10 %
  ImuNoise noise;
  noise.accel_sigma_1s_mps2 = 10 * kMicroG;
  noise.gyro_sigma_1s_radps = 0.01 * kDegPerHour;
  ImuModel imu(paper_preset_errors(), noise, 99);
  const int rate = 50, seconds = 2000;
  std::vector<double> th[3], dv[3];
  const Vec3 th_true(1e-7, 2e-7, 3e-7), dv_true(0.0, 0.0, 0.098);
  for (int k = 0; k < rate * seconds; ++k) {
    Vec3 a = th_true, b = dv_true;
    imu.measure(1.0 / rate, a, b);
    for (int i = 0; i < 3; ++i) {
      th[i].push_back(a[i]);
      dv[i].push_back(b[i]);
    }
  }
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(adev_1s(th[i], rate) / noise.gyro_sigma_1s_radps, 1.0, 0.1) << "gyro " << i;
    EXPECT_NEAR(adev_1s(dv[i], rate) / noise.accel_sigma_1s_mps2, 1.0, 0.1) << "accel " << i;
  }
}

TEST(ImuModel, QuantisationCarriesTheRemainderSoSumsArePreserved) {
  ImuNoise noise;
  noise.dtheta_lsb_rad = 1e-7;
  noise.dv_lsb_mps = 1e-4;
  ImuModel imu(ImuErrors{}, noise, 1);
  Vec3 sum_th = Vec3::Zero(), sum_dv = Vec3::Zero();
  const Vec3 th_true(3.3e-8, -7.7e-8, 1.234e-7), dv_true(1e-5, -3.3e-5, 0.049);
  const int n = 10000;
  for (int k = 0; k < n; ++k) {
    Vec3 a = th_true, b = dv_true;
    imu.measure(0.005, a, b);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(std::remainder(a[i], 1e-7), 0.0, 1e-18);
      EXPECT_NEAR(std::remainder(b[i], 1e-4), 0.0, 1e-15);
    }
    sum_th += a;
    sum_dv += b;
  }
  EXPECT_LT(((sum_th - n * th_true).array().abs() - 1e-7).maxCoeff(), 1e-15);
  EXPECT_LT(((sum_dv - n * dv_true).array().abs() - 1e-4).maxCoeff(), 1e-12);
}

TEST(ImuModel, GaussMarkovBiasHasTheConfiguredStationarySigma) {
  ImuNoise noise;
  noise.gyro_bias_instability_radps = 0.005 * kDegPerHour;
  noise.bias_correlation_s = 0.2;  // short: values 1 s apart are independent
  ImuModel imu(ImuErrors{}, noise, 8);
  const double dt = 0.01;
  double s2 = 0;
  int n = 0;
  for (int k = 0; k < 200000; ++k) {
    Vec3 a = Vec3::Zero(), b = Vec3::Zero();
    imu.measure(dt, a, b);
    if (k % 100 == 0) {
      s2 += (a[0] / dt) * (a[0] / dt);
      ++n;
    }
  }
  EXPECT_NEAR(std::sqrt(s2 / n) / noise.gyro_bias_instability_radps, 1.0, 0.1);
}

TEST(ImuModel, SameSeedSameOutput) {
  ImuNoise noise;
  noise.accel_sigma_1s_mps2 = 10 * kMicroG;
  ImuModel a(ImuErrors{}, noise, 42), b(ImuErrors{}, noise, 42), c(ImuErrors{}, noise, 43);
  Vec3 x1 = Vec3::Zero(), v1 = Vec3::Zero(), x2 = x1, v2 = v1, x3 = x1, v3 = v1;
  a.measure(0.01, x1, v1);
  b.measure(0.01, x2, v2);
  c.measure(0.01, x3, v3);
  EXPECT_EQ(v1, v2);
  EXPECT_NE(v1, v3);
}

}  // namespace
}  // namespace rig::sim
