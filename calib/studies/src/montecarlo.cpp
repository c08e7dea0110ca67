// Monte-Carlo study; see montecarlo.h.
#include "rig/studies/montecarlo.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <exception>
#include <mutex>
#include <thread>

#include "rig/calib/kalman_solver.h"
#include "rig/calib/separated_solver.h"
#include "rig/calib/systematic_solver.h"
#include "rig/sim/record.h"

namespace rig::studies {

MonteCarloRun run_monte_carlo_case(const sim::Scenario& s, uint64_t seed, int index,
                                   const MonteCarloOptions& opt, sim::MemoryRunSink& sink) {
  MonteCarloRun out;
  out.index = index;
  out.seed = seed;
  sink.run.imu.clear();
  sink.run.table.clear();
  sink.run.steps.clear();
  sim::simulate(s, seed, sink);
  const ParamVec& truth = s.errors.k;
  SolveOptions so;
  so.threads = 1;  // parallel over runs instead
  so.max_iterations = opt.max_iterations;
  if (opt.separated) {
    const SeparatedResult p = solve_separated(sink.run);
    out.sep_error = p.estimate.k - truth;
    out.sep_sigma = p.sigma;
    if (opt.warm_start) so.initial = p.estimate;
  }
  const TermVec all_truth = s.true_errors().k;
  for (const TermSet& set : slope_term_sets(opt)) {
    SolveOptions se = so;
    se.terms = set;
    const SystematicResult x = solve_systematic(sink.run, se);
    TermSetOutcome o;
    for (int i : set.indices()) {
      o.error[i] = x.estimate_all.k[i] - all_truth[i];
      o.sigma[i] = x.sigma_all[i];
    }
    o.converged = x.converged;
    out.term_sets.push_back(o);
  }
  const SystematicResult r = solve_systematic(sink.run, so);
  out.sys_error = r.estimate.k - truth;
  out.sys_sigma = r.sigma;
  out.sys_iterations = r.iterations;
  out.sys_converged = r.converged;
  out.residual_sigma_mps2 = r.residual_sigma_mps2;
  if (opt.kalman) {
    KalmanSolveOptions ko;
    ko.threads = 1;
    ko.max_iterations = opt.max_iterations;
    ko.initial = so.initial;
    // A refusal (the innovation test: a term the set lacks, e.g. Kalman-21
    // on a run with lever arms) is an outcome, counted, not a failed study.
    try {
      const KalmanResult k = solve_kalman(sink.run, ko);
      out.kal_error = k.estimate.k - truth;
      out.kal_sigma = k.sigma;
      out.kal_iterations = k.iterations;
      out.kal_converged = k.converged;
    } catch (const InputError& e) {
      out.kal_refused = true;
      out.kal_refusal = e.what();
    }
    for (const TermSet& set : opt.term_sets) {
      KalmanSolveOptions ke = ko;
      ke.terms = set;
      TermSetOutcome o;
      try {
        const KalmanResult x = solve_kalman(sink.run, ke);
        for (int i : set.indices()) {
          o.error[i] = x.estimate_all.k[i] - all_truth[i];
          o.sigma[i] = x.sigma_all[i];
        }
        o.converged = x.converged;
      } catch (const InputError& e) {
        o.refused = true;
        o.refusal = e.what();
      }
      out.kalman_term_sets.push_back(o);
    }
  }
  return out;
}

ErrorStats error_stats(const std::vector<MonteCarloRun>& runs, bool separated) {
  return separated ? error_stats(runs, &MonteCarloRun::sep_error, &MonteCarloRun::sep_sigma)
                   : error_stats(runs, &MonteCarloRun::sys_error, &MonteCarloRun::sys_sigma);
}

std::vector<TermSet> slope_term_sets(const MonteCarloOptions& opt) {
  std::vector<TermSet> out;
  for (const TermSet& set : opt.term_sets)
    if (!set.has(TermGroup::lever) && !set.has(TermGroup::tGA)) out.push_back(set);
  return out;
}

ErrorStats error_stats(const std::vector<MonteCarloRun>& runs, ParamVec MonteCarloRun::*error,
                       ParamVec MonteCarloRun::*sigma, bool MonteCarloRun::*refused,
                       std::string MonteCarloRun::*refusal) {
  ErrorStats st;
  ParamVec sq = ParamVec::Zero();
  for (const auto& r : runs) {
    if (refused && r.*refused) {
      if (st.refused++ == 0 && refusal) st.refusal = r.*refusal;
      st.refused_seeds.push_back(r.seed);
      continue;
    }
    const ParamVec& e = r.*error;
    st.mean += e;
    sq += e.cwiseProduct(e);
    st.sigma += r.*sigma;
  }
  if (runs.size() == static_cast<size_t>(st.refused)) return st;
  const double n = static_cast<double>(runs.size() - static_cast<size_t>(st.refused));
  st.mean /= n;
  st.rms = (sq / n).cwiseSqrt();
  st.sigma /= n;
  return st;
}

TermSetStats term_set_stats(const std::vector<MonteCarloRun>& runs, size_t k, const TermSet& set,
                            std::vector<TermSetOutcome> MonteCarloRun::*outcomes,
                            const std::string& method) {
  TermSetStats st;
  st.method = method;
  st.terms = set;
  TermVec sq = TermVec::Zero();
  for (const auto& r : runs) {
    const TermSetOutcome& o = (r.*outcomes)[k];
    if (o.refused) {
      if (st.refused++ == 0) st.refusal = o.refusal;
      st.refused_seeds.push_back(r.seed);
      continue;
    }
    if (!o.converged) st.not_converged_seeds.push_back(r.seed);
    st.mean += o.error;
    sq += o.error.cwiseProduct(o.error);
    st.sigma += o.sigma;
    st.not_converged += o.converged ? 0 : 1;
  }
  if (runs.size() == static_cast<size_t>(st.refused)) return st;
  const double n = static_cast<double>(runs.size() - static_cast<size_t>(st.refused));
  st.mean /= n;
  st.rms = (sq / n).cwiseSqrt();
  st.sigma /= n;
  return st;
}

MonteCarloResult run_monte_carlo(const sim::Scenario& s, const MonteCarloOptions& opt) {
  validate(s, s.name);
  const auto t0 = std::chrono::steady_clock::now();
  MonteCarloResult res;
  res.runs.resize(static_cast<size_t>(std::max(0, opt.runs)));
  int jobs = opt.jobs > 0 ? opt.jobs : static_cast<int>(std::thread::hardware_concurrency());
  jobs = std::clamp(jobs, 1, std::max(1, opt.runs));
  std::atomic<int> next{0};
  std::atomic<bool> failed{false};
  std::mutex mu;
  int done = 0;
  std::exception_ptr error;
  // A little headroom: stop errors can lengthen a run by a few samples.
  const auto expected = static_cast<size_t>(sim::expected_imu_samples(s)) * 101 / 100 + 1000;
  auto worker = [&]() {
    sim::MemoryRunSink scratch(expected);
    for (;;) {
      const int i = next.fetch_add(1);
      if (i >= opt.runs || failed.load()) return;
      try {
        res.runs[static_cast<size_t>(i)] =
            run_monte_carlo_case(s, opt.seed + static_cast<uint64_t>(i), i, opt, scratch);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mu);
        if (!error) error = std::current_exception();
        failed = true;
        return;
      }
      std::lock_guard<std::mutex> lock(mu);
      ++done;
      if (opt.progress) opt.progress(done, opt.runs);
    }
  };
  std::vector<std::thread> pool;
  for (int j = 1; j < jobs; ++j) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
  res.systematic = error_stats(res.runs, false);
  if (opt.separated) res.separated = error_stats(res.runs, true);
  if (opt.kalman)
    res.kalman = error_stats(res.runs, &MonteCarloRun::kal_error, &MonteCarloRun::kal_sigma,
                             &MonteCarloRun::kal_refused, &MonteCarloRun::kal_refusal);
  const std::vector<TermSet> slope_sets = slope_term_sets(opt);
  for (size_t k = 0; k < slope_sets.size(); ++k)
    res.term_sets.push_back(term_set_stats(res.runs, k, slope_sets[k]));
  if (opt.kalman)
    for (size_t k = 0; k < opt.term_sets.size(); ++k)
      res.kalman_term_sets.push_back(term_set_stats(res.runs, k, opt.term_sets[k],
                                                    &MonteCarloRun::kalman_term_sets, "kalman"));
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace rig::studies
