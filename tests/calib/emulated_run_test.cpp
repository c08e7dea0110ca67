// The solver on runs of the emulator (sim/), the same engine the demo and
// the daemon's hardware-in-loop tests use.
#include <gtest/gtest.h>

#include "rig/calib/systematic_solver.h"
#include "rig/sim/record.h"
#include "rig/sim/scenario.h"

using namespace rig;

namespace {
rig::Run emulate(const sim::Scenario& s, uint64_t seed) {
  sim::MemoryRunSink sink(static_cast<size_t>(sim::expected_imu_samples(s)));
  sim::simulate(s, seed, sink);
  return std::move(sink.run);
}
sim::Scenario short_paper() {
  sim::Scenario s = sim::paper_scenario();
  s.timing.align_s = 60;
  s.timing.dwell_s = 60;
  s.imu_rate_hz = 50;
  return s;
}
}  // namespace

// GIVEN the paper scenario without noise and without table stop error
// THEN every parameter is within 0.02 ppm, 0.1 ug, 0.02 arcsec, 0.0002 deg/h
TEST(EmulatedRun, NoiseFreePaperScenarioWithinTolerance) {
  sim::Scenario s = short_paper();
  s.noise = sim::ImuNoise{};
  s.stop_error_sigma_rad = 0;
  const SystematicResult r = solve_systematic(emulate(s, 1));
  ASSERT_TRUE(r.converged);
  for (int i = 0; i < kNumParams; ++i) {
    const double tol = param_kind(i) == ParamKind::scale_factor   ? 0.02 * kPpm
                       : param_kind(i) == ParamKind::misalignment ? 0.02 * kArcsec
                       : param_kind(i) == ParamKind::accel_bias   ? 0.1 * kMicroG
                                                                  : 0.0002 * kDegPerHour;
    EXPECT_NEAR(r.estimate.k[i], s.errors.k[i], tol) << kParamNames[i];
  }
}

// GIVEN the paper's noise (10 ug, 0.01 deg/h as 1-s averages) and 1 arcsec
//       table stop errors, other latitude and base azimuth
// THEN every error is within 3.5 predicted sigmas (the solver ignores the
//      table's angles, so its stop errors do not matter)
TEST(EmulatedRun, NoisyRunErrorsWithinPredictedSigma) {
  sim::Scenario s = short_paper();
  s.site.latitude_rad = -20 * kDeg;
  s.base_azimuth_rad = 30 * kDeg;
  for (uint64_t seed : {11u, 12u}) {
    const SystematicResult r = solve_systematic(emulate(s, seed));
    ASSERT_TRUE(r.converged);
    for (int i = 0; i < kNumParams; ++i)
      EXPECT_LT(std::abs(r.estimate.k[i] - s.errors.k[i]), 3.5 * r.sigma[i])
          << "seed " << seed << " " << kParamNames[i];
  }
}
