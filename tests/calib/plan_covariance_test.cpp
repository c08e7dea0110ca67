// The fast predicted covariance of a plan (rig/calib/plan_covariance.h)
// against the all-samples paths it replaces: the slope method's Phi and
// Cov(Y2) from observe_steps on the nominal run, the Kalman filter's
// Cramer-Rao bound from every sample; and against a small Monte-Carlo.
#include "rig/calib/plan_covariance.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cstdio>

#include "rig/calib/cramer_rao.h"
#include "rig/calib/kalman_filter.h"
#include "rig/calib/least_squares.h"
#include "rig/calib/plan_observation.h"
#include "rig/calib/systematic_solver.h"
#include "rig/sim/record.h"
#include "rig/sim/scenario.h"

using namespace rig;

namespace {

NominalRig nominal_rig_of(const sim::Scenario& s, double rate_hz) {
  NominalRig rig;
  rig.info = sim::run_info(s);
  rig.info.imu_rate_hz = rate_hz;
  for (int a = 0; a < base::kNumAxes; ++a)
    rig.axes[a] =
        NominalAxis{s.axes[a].max_rate_radps, s.axes[a].max_accel_radps2, s.axes[a].soft_limited};
  return rig;
}

NoiseDensities paper_noise() {
  const sim::Scenario s = sim::paper_scenario();
  return one_second_average_densities(s.noise.accel_sigma_1s_mps2, s.noise.gyro_sigma_1s_radps);
}

/// The slope method's covariance from all samples of the nominal run: Phi and
/// the noise influences by observe_steps, Cov(Y2) by y2_noise_covariance.
struct SlowSlope {
  Eigen::MatrixXd Phi, cov;
  int rank = 0;
};
SlowSlope slow_slope(const Run& run, const NoiseDensities& q, const TermSet& terms) {
  StepOptions so;
  so.extended = true;
  const auto steps = observe_steps(run, Compensator(), so, 1);
  SlowSlope r;
  Eigen::VectorXd unused;
  stack_observations(steps, terms.indices(), r.Phi, unused);
  const Eigen::MatrixXd R = y2_noise_covariance(steps, q);
  const Eigen::LLT<Eigen::MatrixXd> llt(R);
  const LeastSquaresResult ls =
      solve_least_squares(llt.matrixL().solve(r.Phi), Eigen::VectorXd::Zero(r.Phi.rows()));
  r.cov = ls.cov_unit;
  r.rank = ls.rank;
  return r;
}

/// The paper geometry compressed: 30-s alignments and dwells, 5 deg/s.
sim::Scenario compressed_paper(double rate_hz) {
  sim::Scenario s = sim::paper_scenario();
  s.timing.align_s = 30;
  s.timing.dwell_s = 30;
  s.timing.rate_radps = 5 * kDeg;
  s.imu_rate_hz = rate_hz;
  return s;
}

}  // namespace

// GIVEN the paper plan and the compressed paper plan, paper noise, term sets
//       core, core+Ka2 and core+gsens
// WHEN the slope method's covariance is predicted in closed form and from
//      all samples of the nominal run (observe_steps, the solver's code)
// THEN Phi agrees column by column to 0.5 % of its norm and every sigma to
//      1 % (2 % with gsens); the rank is the same
TEST(PlanCovariance, SlopeMethodEqualsTheAllSamplesPath) {
  const NoiseDensities q = paper_noise();
  for (const double align_s : {300.0, 30.0}) {
    sim::Scenario s = align_s > 100 ? sim::paper_scenario() : compressed_paper(50);
    const NominalRig rig = nominal_rig_of(s, 50);
    const rig::Run run = nominal_run(s.plan, s.timing, rig);
    const NominalTrajectory traj(s.plan, s.timing, rig);
    for (const char* set : {"core", "core+Ka2", "core+gsens"}) {
      PlanCovarianceOptions opt;
      opt.terms = TermSet::parse(set);
      const PlanCovariance fast = predict_systematic(traj, q, opt);
      const SlowSlope slow = slow_slope(run, q, opt.terms);
      const auto idx = opt.terms.indices();
      EXPECT_EQ(fast.rank, slow.rank) << set;
      // Phi from the closed form, column by column.
      Eigen::MatrixXd Phi_fast;
      Eigen::VectorXd unused;
      stack_observations(nominal_step_observations(traj, opt), idx, Phi_fast, unused);
      ASSERT_EQ(Phi_fast.rows(), slow.Phi.rows());
      double worst_phi = 0, worst_sigma = 0;
      for (size_t c = 0; c < idx.size(); ++c) {
        const double rel = (Phi_fast.col(c) - slow.Phi.col(c)).norm() / slow.Phi.col(c).norm();
        worst_phi = std::max(worst_phi, rel);
        EXPECT_LT(rel, 0.005) << set << " " << kTermNames[idx[c]] << " (align " << align_s << " s)";
      }
      if (fast.rank == static_cast<int>(idx.size()) && slow.rank == fast.rank) {
        for (size_t c = 0; c < idx.size(); ++c) {
          const double sf = fast.sigma[idx[c]], ss = std::sqrt(slow.cov(c, c));
          const double rel = std::abs(sf / ss - 1);
          worst_sigma = std::max(worst_sigma, rel);
          // gsens couples the gyro scale factors to the rotations' noise,
          // where both paths' blocks (0.5 deg here, 0.05 s there) leave
          // ~1 % at 5 deg/s (both converge, linearly, to within 0.1 %).
          EXPECT_LT(rel, opt.terms.has(TermGroup::gsens) ? 0.02 : 0.01)
              << set << " " << kTermNames[idx[c]] << " fast " << sf << " slow " << ss << " (align "
              << align_s << " s)";
        }
      }
      std::printf("align %3.0f s %-10s: rank %d, worst Phi column %.3g %%, sigma %.3g %%\n",
                  align_s, set, fast.rank, 100 * worst_phi, 100 * worst_sigma);
    }
  }
}

// GIVEN the paper plan and the compressed one with paper noise
// WHEN the Kalman covariance is predicted in coarse blocks and the
//      Cramer-Rao bound is computed from all samples (cramer_rao_bound)
// THEN every core sigma agrees to 2 %
TEST(PlanCovariance, KalmanEqualsTheAllSamplesCramerRaoBound) {
  const NoiseDensities q = paper_noise();
  for (const double align_s : {300.0, 30.0}) {
    sim::Scenario s = align_s > 100 ? sim::paper_scenario() : compressed_paper(50);
    const NominalRig rig = nominal_rig_of(s, 50);
    const rig::Run run = nominal_run(s.plan, s.timing, rig);
    const CramerRaoBound crb = cramer_rao_bound(run, q);
    const PlanCovariance fast = predict_kalman(NominalTrajectory(s.plan, s.timing, rig), q);
    ASSERT_TRUE(fast.observable());
    double worst = 0;
    for (int i = 0; i < kNumParams; ++i) {
      const double rel = std::abs(fast.sigma[i] / crb.sigma[i] - 1);
      worst = std::max(worst, rel);
      EXPECT_LT(rel, 0.02) << kParamNames[i] << " fast " << fast.sigma[i] << " bound "
                           << crb.sigma[i] << " (align " << align_s << " s)";
    }
    std::printf("align %3.0f s: Kalman vs all-samples bound, worst sigma difference %.3g %%\n",
                align_s, 100 * worst);
  }
}

// GIVEN a plan that turns only the outer axis at one position
// WHEN its covariance is predicted by either method
// THEN it is reported unobservable, naming terms, a slope-method set with
//      lever arms is refused, and the Kalman prediction with them is
//      unobservable too
TEST(PlanCovariance, UnobservablePlansAndSetsAreReported) {
  const sim::Scenario s = sim::paper_scenario();
  Plan p;
  p.name = "outer only";
  PlanPosition pos;
  pos.angle_rad = {0.0, 0.0, 0.0};
  pos.rotations.assign(8, PlanRotation{base::Axis::outer, 0.5 * kPi, 0.0, 0.0, std::nullopt});
  p.positions.push_back(pos);
  PlanTiming t;
  t.align_s = t.dwell_s = 30;
  t.rate_radps = 5 * kDeg;
  const NominalTrajectory traj(p, t, nominal_rig_of(s, 100));
  for (const PlanMethod m : {PlanMethod::systematic, PlanMethod::kalman}) {
    const PlanCovariance c = predict_plan_covariance(m, traj, paper_noise());
    EXPECT_FALSE(c.observable()) << plan_method_name(m);
    EXPECT_FALSE(c.unobservable.empty()) << plan_method_name(m);
    EXPECT_LT(c.rank, kNumParams) << plan_method_name(m);
  }
  PlanCovarianceOptions lever;
  lever.terms = TermSet::parse("core+lever");
  EXPECT_THROW(predict_systematic(traj, paper_noise(), lever), InputError);
  const PlanCovariance k = predict_kalman(traj, paper_noise(), lever);
  EXPECT_FALSE(k.observable());
  EXPECT_FALSE(k.unobservable.empty());
}

// GIVEN the compressed paper plan and the term sets core+Ka2, core+gsens,
//       core+Ka2+lever+tGA (lever and tGA from the turns' rates and
//       angular accelerations)
// WHEN the Kalman covariance is predicted (the set's own state size) and
//      the 46-state filter runs over all samples of the nominal run
// THEN every sigma of the bound (prior information removed from both)
//      agrees to 2 %
TEST(PlanCovariance, KalmanOverTermSetsEqualsTheAllSamplesFilter) {
  const NoiseDensities q = paper_noise();
  const sim::Scenario s = compressed_paper(50);
  const NominalRig rig = nominal_rig_of(s, 50);
  const rig::Run run = nominal_run(s.plan, s.timing, rig);
  const NominalTrajectory traj(s.plan, s.timing, rig);
  for (const char* set : {"core+Ka2", "core+gsens", "core+Ka2+lever+tGA"}) {
    PlanCovarianceOptions opt;
    opt.terms = TermSet::parse(set);
    const PlanCovariance fast = predict_kalman(traj, q, opt);
    ASSERT_TRUE(fast.observable()) << set;
    const TermVec prior = kalman_default_prior_sigma(opt.terms);
    const KalmanPass pass = kalman_pass(run, Compensator{}, q, prior);
    const auto idx = opt.terms.indices();
    const int m = static_cast<int>(idx.size());
    Eigen::MatrixXd Pw(m, m);
    for (int a = 0; a < m; ++a)
      for (int b = 0; b < m; ++b)
        Pw(a, b) = pass.P(idx[a], idx[b]) / (prior[idx[a]] * prior[idx[b]]);
    const Eigen::MatrixXd bound_w = (Pw.inverse() - Eigen::MatrixXd::Identity(m, m)).inverse();
    double worst = 0;
    for (int c = 0; c < m; ++c) {
      const double slow = prior[idx[c]] * std::sqrt(bound_w(c, c));
      const double rel = std::abs(fast.sigma[idx[c]] / slow - 1);
      worst = std::max(worst, rel);
      EXPECT_LT(rel, 0.02) << set << " " << kTermNames[idx[c]];
    }
    std::printf("%-10s: Kalman over the set vs all samples, worst sigma difference %.3g %%\n", set,
                100 * worst);
  }
}
