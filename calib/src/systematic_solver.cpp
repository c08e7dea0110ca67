#include "rig/calib/systematic_solver.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <thread>

namespace rig {

std::vector<std::string> param_names() {
  return std::vector<std::string>(kParamNames.begin(), kParamNames.end());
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

SystematicResult solve_systematic(const Run& run, const SolveOptions& opt) {
  SystematicResult res;
  res.estimate = opt.initial;
  const auto names = param_names();
  for (int it = 1; it <= std::max(1, opt.max_iterations); ++it) {
    const Compensator comp(res.estimate);
    std::vector<StepObservation> steps = observe_steps(run, comp, opt.step, opt.threads);
    Eigen::MatrixXd Phi;
    Eigen::VectorXd Y2;
    stack_observations(steps, Phi, Y2);
    const LeastSquaresResult ls = solve_least_squares(Phi, Y2);
    if (ls.rank < kNumParams)
      throw InputError("the plan leaves " + join_names(ls.unobservable, names) +
                       " unobservable (rank " + std::to_string(ls.rank) + " of 21 from " +
                       std::to_string(steps.size()) +
                       " steps); add rotations that excite them or fix them from another source");
    // Y2 = Phi * (k_true - k_est): the update is the solution itself.
    const ParamVec dk = ls.x;
    res.covariance = ls.s * ls.s * ls.cov_unit;
    res.sigma = res.covariance.diagonal().cwiseSqrt();
    res.estimate.k += dk;
    res.residual_sigma_mps2 = ls.s;
    res.rank = ls.rank;
    res.condition = ls.condition;
    res.steps = std::move(steps);
    res.iterations = it;
    double worst = 0;
    bool small = true;
    for (int i = 0; i < kNumParams; ++i) {
      const double floor = 1e-4 * param_unit_si(i);  // numerical floor for noise-free runs
      const double thr = std::max(opt.tolerance_sigma * res.sigma[i], floor);
      worst = std::max(worst, std::abs(dk[i]) / std::max(res.sigma[i], floor));
      if (std::abs(dk[i]) > thr) small = false;
    }
    res.update_over_sigma.push_back(worst);
    if (opt.progress) opt.progress(it, worst);
    if (small) {
      res.converged = true;
      break;
    }
  }
  return res;
}

}  // namespace rig
