#include "rig/calib/kalman_solver.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>

#include "rig/calib/least_squares.h"
#include "rig/calib/systematic_solver.h"

namespace rig {

namespace {
/// Densities below these (1000x under a navigation-grade unit's) are taken
/// as noise-free data: the filter still needs a positive process noise.
constexpr double kMinGyroDensity = 1e-5 * kDegPerHour * 1e-5 * kDegPerHour;  // rad^2/s
constexpr double kMinAccelDensity = 1e-3 * kMicroG * 1e-3 * kMicroG;         // m^2/s^3
/// The first pass starts from the wide prior: below these densities (10x
/// under a navigation-grade unit's) the posterior would shrink more than
/// double precision can follow (a variance ratio above ~1e12). Its estimate
/// is only the next pass's starting point; that pass uses the true ones.
constexpr double kFirstPassMinGyroDensity = 1e-3 * kDegPerHour * 1e-3 * kDegPerHour;
constexpr double kFirstPassMinAccelDensity = 1.0 * kMicroG * 1.0 * kMicroG;
}  // namespace

Observability observability_of(const ParamMat& P, const ParamVec& prior_sigma) {
  Observability o;
  const ParamVec inv = prior_sigma.cwiseInverse();
  // M = S0^-1 P S0^-1: 1 for a direction the data say nothing about.
  ParamMat M = inv.asDiagonal() * P * inv.asDiagonal();
  M = (0.5 * (M + M.transpose())).eval();
  const Eigen::SelfAdjointEigenSolver<ParamMat> es(M);
  const ParamVec& mu = es.eigenvalues();  // ascending
  for (int j = 0; j < kNumParams; ++j) {
    if (mu[j] < 0.1) {
      ++o.rank;
      continue;
    }
    for (int i = 0; i < kNumParams; ++i)
      if (std::abs(es.eigenvectors()(i, j)) > 0.1 &&
          std::find(o.unobservable.begin(), o.unobservable.end(), i) == o.unobservable.end())
        o.unobservable.push_back(i);
  }
  std::sort(o.unobservable.begin(), o.unobservable.end());
  if (o.rank < kNumParams) {
    o.condition = INFINITY;
    return o;
  }
  // Information (prior-whitened), column-normalised: its eigenvalues are
  // the squared singular values of a column-normalised observation matrix.
  ParamMat info = M.inverse() - ParamMat::Identity();
  const ParamVec d = info.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  info = (d.asDiagonal() * info * d.asDiagonal()).eval();
  const Eigen::SelfAdjointEigenSolver<ParamMat> ei(0.5 * (info + info.transpose()));
  const double lo = ei.eigenvalues()[0], hi = ei.eigenvalues()[kNumParams - 1];
  o.condition = lo > 0 ? std::sqrt(hi / lo) : INFINITY;
  return o;
}

KalmanResult solve_kalman(const Run& run, const KalmanSolveOptions& opt) {
  KalmanResult res;
  res.estimate = opt.initial;
  res.q = opt.q;
  if (res.q.q_gyro.isZero() && res.q.q_accel.isZero()) {
    StepOptions so;
    so.sensitivities = false;
    res.q = estimate_noise_densities(observe_steps(run, Compensator(opt.initial), so, opt.threads));
  }
  res.q.q_gyro = res.q.q_gyro.cwiseMax(kMinGyroDensity);
  res.q.q_accel = res.q.q_accel.cwiseMax(kMinAccelDensity);

  ParamVec prior = opt.prior_sigma;
  std::optional<KalmanDivergence> last_divergence;
  for (int it = 1; it <= std::max(1, opt.max_iterations); ++it) {
    const KalmanPassOptions& po = opt.pass;
    NoiseDensities q = res.q;
    if (it == 1) {
      q.q_gyro = q.q_gyro.cwiseMax(kFirstPassMinGyroDensity);
      q.q_accel = q.q_accel.cwiseMax(kFirstPassMinAccelDensity);
    }
    const KalmanPass pass = kalman_pass(run, Compensator(res.estimate), q, prior, po);
    res.observability = observability_of(pass.P, prior);
    if (res.observability.rank < kNumParams)
      throw InputError("the run leaves " +
                       join_names(res.observability.unobservable, param_names()) +
                       " unobservable (rank " + std::to_string(res.observability.rank) +
                       " of 21 for the Kalman filter); add rotations that excite them or fix "
                       "them from another source");
    res.noise_model_factor = std::sqrt(pass.mean_nis);
    const double scale = std::max(1.0, res.noise_model_factor);
    res.covariance = scale * scale * pass.P;
    res.sigma = res.covariance.diagonal().cwiseSqrt();
    res.estimate.k += pass.dk;
    res.iterations = it;
    res.updates = pass.updates;
    res.steps = pass.steps;
    // Only the last pass is judged: an earlier one linearises about an
    // estimate still far off (after the first, thousands of sigma), whose
    // innovations in a fast multi-axis move exceed their prediction with no
    // fault in the data.
    last_divergence = pass.divergence;
    double worst = 0;
    bool small = true;
    for (int i = 0; i < kNumParams; ++i) {
      const double floor = 1e-4 * param_unit_si(i);  // numerical floor for noise-free runs
      const double sig = std::max(res.sigma[i], floor);
      worst = std::max(worst, std::abs(pass.dk[i]) / sig);
      if (std::abs(pass.dk[i]) > std::max(opt.tolerance_sigma * res.sigma[i], floor)) small = false;
    }
    res.update_over_sigma.push_back(worst);
    if (opt.progress) opt.progress(it, worst);
    if (small) {
      res.converged = true;
      break;
    }
    for (int i = 0; i < kNumParams; ++i)
      prior[i] = std::min(opt.prior_sigma[i],
                          std::max(opt.later_prior_sigmas * res.sigma[i], 1e-2 * param_unit_si(i)));
  }
  if (last_divergence) throw InputError(last_divergence->what);
  return res;
}

std::string kalman_summary_json(const KalmanResult& r) {
  nlohmann::json extra;
  extra["iterations"] = r.iterations;
  extra["converged"] = r.converged;
  extra["rank"] = r.observability.rank;
  extra["condition"] = r.observability.condition;
  extra["noise_model_factor"] = r.noise_model_factor;
  extra["updates_per_pass"] = r.updates;
  extra["update_over_sigma"] = r.update_over_sigma;
  extra["noise_density"] = {{"gyro_rad2ps", {r.q.q_gyro.x(), r.q.q_gyro.y(), r.q.q_gyro.z()}},
                            {"accel_m2ps3", {r.q.q_accel.x(), r.q.q_accel.y(), r.q.q_accel.z()}}};
  nlohmann::json steps = nlohmann::json::array();
  for (const auto& s : r.steps)
    steps.push_back({{"step", s.step}, {"mean_nis", s.mean_nis}, {"updates", s.updates}});
  extra["innovations"] = steps;
  return extra.dump();
}

}  // namespace rig
