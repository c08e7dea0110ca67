// RestLevel: when an IMU sample still turns, against the rates at rest.
#include "rig/daemon/rest_level.h"

#include <gtest/gtest.h>

#include <random>

namespace rig::daemon {
namespace {

// GIVEN no samples at rest yet
// THEN nothing is called turning (the sequencer falls back to the polls)
TEST(RestLevel, UnknownUntilEnoughSamplesAtRest) {
  RestLevel r;
  for (uint64_t i = 0; i + 1 < RestLevel::kMinSamples; ++i) r.add_rest(7.3e-5);
  EXPECT_FALSE(r.ready());
  EXPECT_FALSE(r.turning(1.0));
  r.add_rest(7.3e-5);
  EXPECT_TRUE(r.ready());
  EXPECT_TRUE(r.turning(1.0));
}

// GIVEN samples at rest: the earth rate plus noise
// THEN the threshold is their mean plus 8 sigma or at least the floor, a
//      turn's rate is turning and a rest sample is not
TEST(RestLevel, ThresholdIsTheMeanPlusEightSigmaOrTheFloor) {
  std::mt19937_64 rng(7);
  {
    // Quiet (navigation grade): the floor.
    RestLevel r;
    std::normal_distribution<double> n(7.3e-5, 1e-7);
    for (int i = 0; i < 2000; ++i) r.add_rest(n(rng));
    EXPECT_NEAR(r.threshold_radps(), 7.3e-5 + RestLevel::kFloorRadps, 1e-6);
    EXPECT_FALSE(r.turning(1.5e-4));
    EXPECT_TRUE(r.turning(2e-4));  // 11 ms before a stop at 1 deg/s^2
  }
  {
    // Noisy (tactical grade, 0.02 rad/s a sample): 8 sigma.
    RestLevel r;
    std::normal_distribution<double> n(0.03, 0.02);
    double max_rest = 0;
    for (int i = 0; i < 20000; ++i) {
      const double x = n(rng);
      r.add_rest(x);
      max_rest = std::max(max_rest, x);
    }
    EXPECT_NEAR(r.threshold_radps(), 0.03 + 8 * 0.02, 0.004);
    EXPECT_LT(max_rest, r.threshold_radps());  // its own rest samples never turn
    EXPECT_TRUE(r.turning(0.35));              // 20 deg/s
  }
  RestLevel r;
  for (int i = 0; i < 100; ++i) r.add_rest(1e-4);
  r.reset();
  EXPECT_FALSE(r.ready());
}

}  // namespace
}  // namespace rig::daemon
