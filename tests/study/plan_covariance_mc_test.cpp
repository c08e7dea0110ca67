// The fast predicted covariance of a plan (rig/calib/plan_covariance.h)
// against a Monte-Carlo of emulated runs of the same plan: the compressed
// paper plan (30-s windows, 5 deg/s, 100 Hz), paper errors and noise, 60
// runs solved by the slope method and the Kalman estimator. The RMS/sigma
// of 60 runs scatters by ~0.09, so [0.7, 1.3] is a ~3.3-sigma band.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "rig/calib/plan_covariance.h"
#include "rig/studies/montecarlo.h"
#include "rig/studies/scenario_rig.h"

namespace rig {
namespace {

TEST(PlanCovarianceMonteCarlo, PredictedSigmaMatchesTheRmsOfEmulatedRuns) {
  // GIVEN the compressed paper plan with the paper's errors and noise
  sim::Scenario s = sim::paper_scenario();
  s.timing.align_s = 30;
  s.timing.dwell_s = 30;
  s.timing.rate_radps = 5 * kDeg;
  s.imu_rate_hz = 100;
  // WHEN its covariance is predicted from the nominal trajectory alone
  const NominalTrajectory traj(s.plan, s.timing, studies::scenario_nominal_rig(s));
  const NoiseDensities q = studies::scenario_noise_densities(s);
  const PlanCovariance sys = predict_systematic(traj, q);
  const PlanCovariance kal = predict_kalman(traj, q);
  ASSERT_TRUE(sys.observable());
  ASSERT_TRUE(kal.observable());
  // AND 60 runs are emulated and solved by both estimators
  studies::MonteCarloOptions opt;
  opt.runs = 60;
  opt.seed = 3000;
  opt.kalman = true;
  const studies::MonteCarloResult r = studies::run_monte_carlo(s, opt);
  ASSERT_EQ(r.runs.size(), 60u);
  // THEN the RMS error over the runs is within [0.7, 1.3] of the predicted
  //      sigma, and the estimators' mean reported sigma within 10 % of it
  std::printf("%-5s %12s %12s %12s %12s\n", "term", "slope RMS/s", "rep/pred", "kalman RMS/s",
              "rep/pred");
  for (int i = 0; i < kNumParams; ++i) {
    const double rs = r.systematic.rms[i] / sys.sigma[i];
    const double rk = r.kalman.rms[i] / kal.sigma[i];
    const double ps = r.systematic.sigma[i] / sys.sigma[i];
    const double pk = r.kalman.sigma[i] / kal.sigma[i];
    std::printf("%-5s %12.3f %12.3f %12.3f %12.3f\n", std::string(kParamNames[i]).c_str(), rs, ps,
                rk, pk);
    EXPECT_GE(rs, 0.7) << kParamNames[i];
    EXPECT_LE(rs, 1.3) << kParamNames[i];
    EXPECT_GE(rk, 0.7) << kParamNames[i];
    EXPECT_LE(rk, 1.3) << kParamNames[i];
    EXPECT_NEAR(ps, 1.0, 0.1) << kParamNames[i];
    EXPECT_NEAR(pk, 1.0, 0.1) << kParamNames[i];
  }
}

}  // namespace
}  // namespace rig
