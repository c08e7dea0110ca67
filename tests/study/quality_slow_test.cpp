// The quality gate of `rigcal solve` (calib/run_quality.h) against honest
// runs: emulated paper runs with Gauss-Markov bias instability must show no
// outliers, converge and have a noise-model factor below
// kMaxNoiseModelFactor. Prints the factor's distribution (the numbers in
// calib/README.md "Quality checks"). RIG_QUALITY_RUNS sets the runs per
// case (default 20).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "rig/calib/run_quality.h"
#include "rig/calib/systematic_solver.h"
#include "rig/sim/record.h"
#include "rig/sim/scenario.h"

namespace rig {
namespace {

struct BiasCase {
  const char* name;
  double gyro_dph, accel_ug, correlation_s;
};

class HonestRuns : public ::testing::TestWithParam<BiasCase> {};

TEST_P(HonestRuns, PassTheQualityGate) {
  // GIVEN the paper scenario with bias instability on every axis
  const BiasCase& c = GetParam();
  sim::Scenario s = sim::paper_scenario();
  s.noise.gyro_bias_instability_radps = c.gyro_dph * kDegPerHour;
  s.noise.accel_bias_instability_mps2 = c.accel_ug * kMicroG;
  s.noise.bias_correlation_s = c.correlation_s;
  const char* env = std::getenv("RIG_QUALITY_RUNS");
  const int runs = env ? std::max(1, std::atoi(env)) : 20;
  // WHEN each run is emulated, checked for outliers and solved
  std::vector<double> factors;
  sim::MemoryRunSink sink(static_cast<size_t>(sim::expected_imu_samples(s)));
  for (int i = 0; i < runs; ++i) {
    sink.run.imu.clear();
    sink.run.table.clear();
    sink.run.steps.clear();
    sim::simulate(s, 5000 + static_cast<uint64_t>(i), sink);
    const auto outliers = find_imu_outliers(sink.run);
    EXPECT_TRUE(outliers.empty()) << c.name << " run " << i << ": "
                                  << describe_outlier(sink.run, outliers.front());
    const SystematicResult r = solve_systematic(sink.run);
    // THEN the gate lets it through
    const auto problems = solve_problems(r);
    EXPECT_TRUE(problems.empty()) << c.name << " run " << i << ": " << problems.front();
    factors.push_back(r.noise_model_factor);
  }
  std::sort(factors.begin(), factors.end());
  auto q = [&](double p) { return factors[static_cast<size_t>(p * (factors.size() - 1))]; };
  std::printf("%s: %d runs, noise-model factor min %.3f median %.3f p90 %.3f max %.3f\n", c.name,
              runs, factors.front(), q(0.5), q(0.9), factors.back());
}

INSTANTIATE_TEST_SUITE_P(Bias, HonestRuns,
                         ::testing::Values(BiasCase{"white_only", 0.0, 0.0, 3600.0},
                                           BiasCase{"bi_equal_noise_1h", 0.01, 10.0, 3600.0},
                                           BiasCase{"bi_equal_noise_300s", 0.01, 10.0, 300.0},
                                           BiasCase{"bi_3x_noise_300s", 0.03, 30.0, 300.0}),
                         [](const auto& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace rig
