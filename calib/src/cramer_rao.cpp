#include "rig/calib/cramer_rao.h"

#include <Eigen/LU>

#include "rig/calib/kalman_solver.h"
#include "rig/calib/least_squares.h"
#include "rig/calib/systematic_solver.h"

namespace rig {

NoiseDensities one_second_average_densities(double accel_mps2, double gyro_radps) {
  // The mean of white noise of density q over 1 s has variance q * 1 s.
  NoiseDensities q;
  q.q_accel = Vec3::Constant(accel_mps2 * accel_mps2);
  q.q_gyro = Vec3::Constant(gyro_radps * gyro_radps);
  return q;
}

CramerRaoBound cramer_rao_bound(const Run& nominal, const NoiseDensities& q,
                                const KalmanPassOptions& opt) {
  const TermVec prior_all = kalman_default_prior_sigma();  // the core terms
  const KalmanPass pass = kalman_pass(nominal, Compensator{}, q, prior_all, opt);
  const Observability o = observability_of(pass.P, prior_all);
  if (o.rank < kNumParams)
    throw InputError("the plan leaves " + join_names(o.unobservable, param_names()) +
                     " unobservable (rank " + std::to_string(o.rank) + " of 21)");
  // Fisher information = P^-1 - prior^-1, computed prior-whitened.
  const ParamVec prior = prior_all.head<kNumParams>();
  const ParamVec inv = prior.cwiseInverse();
  const ParamMat M =
      inv.asDiagonal() * pass.P.topLeftCorner<kNumParams, kNumParams>() * inv.asDiagonal();
  const ParamMat info_w = M.inverse() - ParamMat::Identity();
  CramerRaoBound b;
  b.covariance = prior.asDiagonal() * info_w.inverse() * prior.asDiagonal();
  b.covariance = (0.5 * (b.covariance + b.covariance.transpose())).eval();
  b.sigma = b.covariance.diagonal().cwiseSqrt();
  return b;
}

}  // namespace rig
