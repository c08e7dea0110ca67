#include "rig/calib/systematic_solver.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <exception>
#include <nlohmann/json.hpp>
#include <thread>

#include <Eigen/Cholesky>

#include "rig/calib/noise_model.h"

namespace rig {

std::vector<std::string> param_names() {
  return std::vector<std::string>(kParamNames.begin(), kParamNames.end());
}

std::vector<std::string> term_names() {
  return std::vector<std::string>(kTermNames.begin(), kTermNames.end());
}

std::vector<StepObservation> observe_steps(const Run& run, const Compensator& comp,
                                           const StepOptions& opt, int threads) {
  const size_t n = run.steps.size();
  std::vector<StepObservation> out(n);
  unsigned nt = threads > 0 ? static_cast<unsigned>(threads) : std::thread::hardware_concurrency();
  nt = std::max(1u, std::min<unsigned>(nt, static_cast<unsigned>(n)));
  std::atomic<size_t> next{0};
  std::vector<std::exception_ptr> errors(n);
  auto work = [&] {
    for (size_t k; (k = next.fetch_add(1)) < n;) {
      try {
        out[k] = observe_step(run, run.steps[k], comp, opt);
      } catch (...) {
        errors[k] = std::current_exception();
      }
    }
  };
  std::vector<std::thread> pool;
  for (unsigned t = 1; t < nt; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);  // the first step's error, in step order
  return out;
}

void stack_observations(const std::vector<StepObservation>& steps, Eigen::MatrixXd& Phi,
                        Eigen::VectorXd& Y2) {
  const int m = 3 * static_cast<int>(steps.size());
  Phi.resize(m, kNumParams);
  Y2.resize(m);
  for (size_t k = 0; k < steps.size(); ++k) {
    Phi.block<3, kNumParams>(3 * k, 0) = steps[k].Phi;
    Y2.segment<3>(3 * k) = steps[k].fit.Y2();
  }
}

void stack_observations(const std::vector<StepObservation>& steps, const std::vector<int>& terms,
                        Eigen::MatrixXd& Phi, Eigen::VectorXd& Y2) {
  const int m = 3 * static_cast<int>(steps.size());
  Phi.resize(m, static_cast<int>(terms.size()));
  Y2.resize(m);
  for (size_t k = 0; k < steps.size(); ++k) {
    for (size_t c = 0; c < terms.size(); ++c) {
      if (terms[c] < kNumParams)
        Phi.block<3, 1>(3 * k, c) = steps[k].Phi.col(terms[c]);
      else
        Phi.block<3, 1>(3 * k, c) = steps[k].Phi_ext.col(terms[c] - kNumParams);
    }
    Y2.segment<3>(3 * k) = steps[k].fit.Y2();
  }
}

SystematicResult solve_systematic(const Run& run, const SolveOptions& opt) {
  SystematicResult res;
  res.terms = opt.terms;
  ExtendedErrors est(opt.initial);
  std::vector<bool> fixed(kNumTerms, false);
  for (const FixedTerm& f : opt.fixed) {
    est.k[f.index] = f.value_si;
    fixed[f.index] = true;
  }
  // Lever arms and tGA act only while the table turns: the dwell slopes do
  // not see them (their Phi columns are ~0), so they must be given.
  std::vector<int> estimated, refused;
  for (int i : opt.terms.indices()) {
    if (fixed[i]) continue;
    const TermGroup g = term_group(i);
    (g == TermGroup::lever || g == TermGroup::tGA ? refused : estimated).push_back(i);
  }
  const std::vector<std::string> all_names = term_names();
  if (!refused.empty())
    throw InputError("the slope method cannot observe " + join_names(refused, all_names) +
                     " (term set " + opt.terms.str() +
                     "): lever arms and tGA act only while the table turns, and the dwell "
                     "slopes do not see them; pin each with --fix NAME=VALUE (SI) or use "
                     "--method kalman");
  if (estimated.empty())
    throw InputError("every term of the set " + opt.terms.str() +
                     " is fixed; leave some to estimate");
  std::vector<std::string> names;
  for (int i : estimated) names.emplace_back(kTermNames[i]);
  res.estimated = estimated;
  const int m = static_cast<int>(estimated.size());
  // Beyond the core the samples are compensated as a stream (tGA and the
  // lever arms need the neighbours): a copy of the run, refilled per pass.
  bool stream = !opt.terms.is_core();
  for (int i = kNumParams; i < kNumTerms; ++i) stream = stream || est.k[i] != 0.0;
  Run work;
  if (stream) {
    work.info = run.info;
    work.table = run.table;
    work.steps = run.steps;
  }
  // The linearisation in use: each step's Phi and noise influences, the
  // stacked Phi and the whitening factor of Cov(Y2).
  std::vector<StepObservation> lin;
  Eigen::MatrixXd Phi;
  Eigen::LLT<Eigen::MatrixXd> llt;
  bool relinearize = true;
  double prev_worst = 0;
  for (int it = 1; it <= std::max(1, opt.max_iterations); ++it) {
    Compensator comp(est.core());
    if (stream) {
      work.imu = run.imu;
      compensate_samples(est, first_prev_t(run), work.imu);
      comp = Compensator();
    }
    StepOptions so = opt.step;
    so.sensitivities = relinearize;
    so.extended = so.extended || !opt.terms.is_core();
    std::vector<StepObservation> steps = observe_steps(stream ? work : run, comp, so, opt.threads);
    if (relinearize) {
      lin = std::move(steps);
      Eigen::VectorXd unused;
      stack_observations(lin, estimated, Phi, unused);
      if (opt.noise_model) {
        // Generalised least squares with the noise model's Cov(Y2): whiten
        // with its Cholesky factor. A tiny ridge keeps a noise-free run
        // (R = 0) solvable; there the result is ordinary least squares.
        res.q = estimate_noise_densities(lin);
        Eigen::MatrixXd R = y2_noise_covariance(lin, res.q);
        const double ridge = 1e-12 * R.trace() / R.rows() + 1e-30;
        R.diagonal().array() += ridge;
        llt.compute(R);
      }
      ++res.linearizations;
    } else {
      // Chord pass: this pass's fits with the linearisation's Phi and noise
      // influences (what StepOptions::sensitivities left out).
      for (size_t k = 0; k < lin.size(); ++k) {
        steps[k].Phi = lin[k].Phi;
        steps[k].Phi_ext = lin[k].Phi_ext;
        steps[k].noise.swap(lin[k].noise);
      }
      lin = std::move(steps);
    }
    Eigen::VectorXd Y2(3 * static_cast<int>(lin.size()));
    for (size_t k = 0; k < lin.size(); ++k) Y2.segment<3>(3 * k) = lin[k].fit.Y2();
    LeastSquaresResult ls;
    if (opt.noise_model) {
      ls = solve_least_squares(llt.matrixL().solve(Phi), llt.matrixL().solve(Y2));
      // The model gives the shape of Cov(Y2); its scale comes from the data:
      // the whitened residual variance (~1 when the model explains the
      // scatter), so unmodelled noise raises sigma and a pessimistic
      // density estimate lowers it.
      res.noise_model_factor = ls.s;
    } else {
      ls = solve_least_squares(Phi, Y2);
    }
    const double factor = ls.s * ls.s;
    if (ls.rank < m) {
      char cond[32];
      std::snprintf(cond, sizeof cond, "%.3g", ls.condition);
      throw InputError("the plan leaves " + join_names(ls.unobservable, names) +
                       " unobservable (rank " + std::to_string(ls.rank) + " of " +
                       std::to_string(m) + ", condition " + cond + ", from " +
                       std::to_string(lin.size()) + " steps, term set " + opt.terms.str() +
                       "); add rotations that excite them or fix them from another source "
                       "(--fix NAME=VALUE)");
    }
    // Y2 = Phi * (k_true - k_est): the update is the solution itself.
    const Eigen::VectorXd dk = ls.x;
    res.covariance_estimated = factor * ls.cov_unit;
    for (int c = 0; c < m; ++c) {
      est.k[estimated[c]] += dk[c];
      res.sigma_all[estimated[c]] = std::sqrt(res.covariance_estimated(c, c));
    }
    {
      const Eigen::VectorXd r = Y2 - Phi * ls.x;
      res.residual_sigma_mps2 = std::sqrt(r.squaredNorm() / std::max(1, int(r.size()) - ls.rank));
    }
    res.rank = ls.rank;
    res.condition = ls.condition;
    res.iterations = it;
    double worst = 0;
    bool small = true;
    const bool was_chord = !relinearize;
    relinearize = false;
    for (int c = 0; c < m; ++c) {
      const int i = estimated[c];
      const double floor = 1e-4 * term_unit_si(i);  // numerical floor for noise-free runs
      const double sig = std::max(res.sigma_all[i], floor);
      const double thr = std::max(opt.tolerance_sigma * res.sigma_all[i], floor);
      worst = std::max(worst, std::abs(dk[c]) / sig);
      if (std::abs(dk[c]) > thr) small = false;
      if (std::abs(dk[c]) > opt.relinearize_sigma * sig) relinearize = true;
    }
    // A chord pass that did not shrink the update tenfold means Phi is too
    // far from the estimate's: relinearise (Gauss-Newton from here).
    if (was_chord && worst > 0.1 * prev_worst) relinearize = true;
    prev_worst = worst;
    res.update_over_sigma.push_back(worst);
    if (opt.progress) opt.progress(it, worst);
    if (small) {
      res.converged = true;
      break;
    }
  }
  res.estimate_all = est;
  res.estimate = est.core();
  res.sigma = res.sigma_all.head<kNumParams>();
  res.covariance.setZero();
  for (int a = 0; a < m; ++a)
    for (int b = 0; b < m; ++b)
      if (estimated[a] < kNumParams && estimated[b] < kNumParams)
        res.covariance(estimated[a], estimated[b]) = res.covariance_estimated(a, b);
  res.steps = std::move(lin);
  return res;
}

Calibration term_set_calibration(const std::string& method, const TermSet& terms,
                                 const ExtendedErrors& estimate_all, const TermVec& sigma_all,
                                 const std::vector<int>& estimated,
                                 const Eigen::MatrixXd& covariance_estimated) {
  Calibration c;
  c.method = method;
  c.parameters = estimate_all.core();
  c.sigma = sigma_all.head<kNumParams>();
  c.has_sigma = true;
  c.terms = terms;
  c.extended.tail<kNumTerms - kNumParams>() = estimate_all.k.tail<kNumTerms - kNumParams>();
  c.extended_sigma.tail<kNumTerms - kNumParams>() = sigma_all.tail<kNumTerms - kNumParams>();
  for (int i : estimated) c.covariance_names.emplace_back(kTermNames[i]);
  c.covariance = covariance_estimated;
  return c;
}

Calibration systematic_calibration(const SystematicResult& r, const std::string& method) {
  return term_set_calibration(method, r.terms, r.estimate_all, r.sigma_all, r.estimated,
                              r.covariance_estimated);
}

std::string systematic_summary_json(const SystematicResult& r) {
  nlohmann::json extra;
  extra["iterations"] = r.iterations;
  extra["converged"] = r.converged;
  extra["linearizations"] = r.linearizations;
  extra["rank"] = r.rank;
  extra["terms"] = r.terms.str();
  nlohmann::json est = nlohmann::json::array();
  for (int i : r.estimated) est.push_back(std::string(kTermNames[i]));
  extra["estimated"] = est;
  extra["condition"] = r.condition;
  extra["residual_sigma_mps2"] = r.residual_sigma_mps2;
  extra["noise_model_factor"] = r.noise_model_factor;
  extra["noise_density"] = {{"gyro_rad2ps", {r.q.q_gyro.x(), r.q.q_gyro.y(), r.q.q_gyro.z()}},
                            {"accel_m2ps3", {r.q.q_accel.x(), r.q.q_accel.y(), r.q.q_accel.z()}}};
  nlohmann::json fits = nlohmann::json::array();
  for (const auto& s : r.steps) {
    nlohmann::json f;
    f["step"] = s.step;
    f["Y2_mps2"] = {s.fit.axis[0].Y2, s.fit.axis[1].Y2, s.fit.axis[2].Y2};
    f["Y1_mps3"] = {s.fit.axis[0].Y1, s.fit.axis[1].Y1, s.fit.axis[2].Y1};
    f["C_mps"] = {s.fit.axis[0].C, s.fit.axis[1].C, s.fit.axis[2].C};
    f["residual_rms_mps"] = {s.fit.axis[0].residual_rms, s.fit.axis[1].residual_rms,
                             s.fit.axis[2].residual_rms};
    fits.push_back(f);
  }
  extra["fits"] = fits;
  return extra.dump();
}

}  // namespace rig
