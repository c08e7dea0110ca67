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

Observability observability_of(const TermMat& P, const TermVec& prior_sigma) {
  Observability o;
  std::vector<int> in_state;
  for (int i = 0; i < kNumTerms; ++i)
    if (prior_sigma[i] > 0) in_state.push_back(i);
  const int n = static_cast<int>(in_state.size());
  // M = S0^-1 P S0^-1 over the terms in the state: 1 for a direction the
  // data say nothing about.
  Eigen::MatrixXd M(n, n);
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b)
      M(a, b) = P(in_state[a], in_state[b]) / (prior_sigma[in_state[a]] * prior_sigma[in_state[b]]);
  M = (0.5 * (M + M.transpose())).eval();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(M);
  const Eigen::VectorXd& mu = es.eigenvalues();  // ascending
  for (int j = 0; j < n; ++j) {
    if (mu[j] < 0.1) {
      ++o.rank;
      continue;
    }
    for (int a = 0; a < n; ++a)
      if (std::abs(es.eigenvectors()(a, j)) > 0.1 &&
          std::find(o.unobservable.begin(), o.unobservable.end(), in_state[a]) ==
              o.unobservable.end())
        o.unobservable.push_back(in_state[a]);
  }
  std::sort(o.unobservable.begin(), o.unobservable.end());
  if (o.rank < n) {
    o.condition = INFINITY;
    return o;
  }
  // Information (prior-whitened), column-normalised: its eigenvalues are
  // the squared singular values of a column-normalised observation matrix.
  Eigen::MatrixXd info = M.inverse() - Eigen::MatrixXd::Identity(n, n);
  const Eigen::VectorXd d = info.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  info = (d.asDiagonal() * info * d.asDiagonal()).eval();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> ei(0.5 * (info + info.transpose()));
  const double lo = ei.eigenvalues()[0], hi = ei.eigenvalues()[n - 1];
  o.condition = lo > 0 ? std::sqrt(hi / lo) : INFINITY;
  return o;
}

KalmanResult solve_kalman(const Run& run, const KalmanSolveOptions& opt) {
  KalmanResult res;
  res.terms = opt.terms;
  ExtendedErrors est(opt.initial);
  // Pinned terms: compensated at their value, not in the state (zero prior).
  std::vector<bool> fixed(kNumTerms, false);
  for (const FixedTerm& f : opt.fixed) {
    est.k[f.index] = f.value_si;
    fixed[f.index] = true;
  }
  for (int i : opt.terms.indices())
    if (!fixed[i]) res.estimated.push_back(i);
  if (res.estimated.empty())
    throw InputError("every term of the set " + opt.terms.str() +
                     " is fixed; leave some to estimate");
  const std::vector<std::string> all_names = term_names();
  const int m = static_cast<int>(res.estimated.size());
  res.q = opt.q;
  if (res.q.q_gyro.isZero() && res.q.q_accel.isZero()) {
    StepOptions so;
    so.sensitivities = false;
    res.q = estimate_noise_densities(observe_steps(run, Compensator(opt.initial), so, opt.threads));
  }
  res.q.q_gyro = res.q.q_gyro.cwiseMax(kMinGyroDensity);
  res.q.q_accel = res.q.q_accel.cwiseMax(kMinAccelDensity);
  // Beyond the core the samples are compensated as a stream (the feedback
  // of every term): a copy of the run, refilled per pass. The core alone
  // is compensated per sample inside the pass, as before.
  bool stream = !opt.terms.is_core();
  for (int i = kNumParams; i < kNumTerms; ++i) stream = stream || est.k[i] != 0.0;
  Run work;
  if (stream) {
    work.info = run.info;
    work.table = run.table;
    work.steps = run.steps;
  }

  TermVec prior = TermVec::Zero();
  for (int i : res.estimated) prior[i] = opt.prior_sigma[i];
  const TermVec first_prior = prior;
  std::optional<KalmanDivergence> last_divergence;
  for (int it = 1; it <= std::max(1, opt.max_iterations); ++it) {
    const KalmanPassOptions& po = opt.pass;
    NoiseDensities q = res.q;
    if (it == 1) {
      q.q_gyro = q.q_gyro.cwiseMax(kFirstPassMinGyroDensity);
      q.q_accel = q.q_accel.cwiseMax(kFirstPassMinAccelDensity);
    }
    Compensator comp(est.core());
    if (stream) {
      work.imu = run.imu;
      compensate_samples(est, first_prev_t(run), work.imu);
      comp = Compensator();
    }
    const KalmanPass pass = kalman_pass(stream ? work : run, comp, q, prior, po);
    res.observability = observability_of(pass.P, prior);
    if (res.observability.rank < m)
      throw InputError(
          "the run leaves " + join_names(res.observability.unobservable, all_names) +
          " unobservable (rank " + std::to_string(res.observability.rank) + " of " +
          std::to_string(m) + " for the Kalman filter, term set " + opt.terms.str() +
          "); add rotations that excite them, or pin each with --fix NAME=VALUE (SI) from "
          "another source");
    res.noise_model_factor = std::sqrt(pass.mean_nis);
    const double scale = std::max(1.0, res.noise_model_factor);
    const TermMat cov = scale * scale * pass.P;
    res.sigma_all = cov.diagonal().cwiseSqrt();
    res.covariance_estimated.resize(m, m);
    for (int a = 0; a < m; ++a)
      for (int b = 0; b < m; ++b)
        res.covariance_estimated(a, b) = cov(res.estimated[a], res.estimated[b]);
    res.covariance = cov.topLeftCorner<kNumParams, kNumParams>();
    res.sigma = res.sigma_all.head<kNumParams>();
    est.k += pass.dk;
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
    for (int i : res.estimated) {
      const double floor = 1e-4 * term_unit_si(i);  // numerical floor for noise-free runs
      const double sig = std::max(res.sigma_all[i], floor);
      worst = std::max(worst, std::abs(pass.dk[i]) / sig);
      if (std::abs(pass.dk[i]) > std::max(opt.tolerance_sigma * res.sigma_all[i], floor))
        small = false;
    }
    res.update_over_sigma.push_back(worst);
    if (opt.progress) opt.progress(it, worst);
    if (small) {
      res.converged = true;
      break;
    }
    for (int i : res.estimated)
      prior[i] = std::min(first_prior[i], std::max(opt.later_prior_sigmas * res.sigma_all[i],
                                                   1e-2 * term_unit_si(i)));
  }
  res.estimate_all = est;
  res.estimate = est.core();
  if (last_divergence) throw InputError(last_divergence->what);
  return res;
}

std::string kalman_summary_json(const KalmanResult& r) {
  nlohmann::json extra;
  extra["iterations"] = r.iterations;
  extra["converged"] = r.converged;
  extra["rank"] = r.observability.rank;
  extra["terms"] = r.terms.str();
  nlohmann::json est = nlohmann::json::array();
  for (int i : r.estimated) est.push_back(std::string(kTermNames[i]));
  extra["estimated"] = est;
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

Calibration kalman_calibration(const KalmanResult& r) {
  return term_set_calibration("kalman", r.terms, r.estimate_all, r.sigma_all, r.estimated,
                              r.covariance_estimated);
}

}  // namespace rig
