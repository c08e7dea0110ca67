// The plan design search; see plan_design.h and calib/README.md "Designing
// a plan".
#include "rig/calib/plan_design.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <mutex>
#include <random>
#include <thread>

namespace rig {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
/// Shortest window a design uses (s): the solvers refuse below 5 s.
constexpr double kMinWindowS = 6.0;
/// Rate levels: the table's limit / sqrt(2)^level, down to 1/32 of it (the
/// slope method likes slow turns: a gyro bias acts on the attitude for the
/// whole turn, which is how its dwell slopes see it).
constexpr int kMaxRateLevel = 10;

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}
std::string minutes(double s) {
  return fmt("%.1f min", s / 60.0);
}

struct Turn {
  int axis = 0;
  int quarters = 1;  ///< +-1: +-90 deg, +-2: +-180 deg
};

/// One position and a chain of turns; the windows scale with the budget.
struct Chain {
  std::array<int, base::kNumAxes> start{};  ///< start angles, 45-deg units
  std::vector<Turn> turns;
  int rate_level = 0;         ///< rate = the axis' limit / 2^level
  std::vector<double> share;  ///< per-step dwell weight (mean ~1)
  double align_share = 1.0;
};

/// A plan with a window scale D (s): windows are their share times D.
using PlanOfScale = std::function<Plan(double)>;

Plan chain_plan(const Chain& c, const DesignTable& t, double D) {
  Plan p;
  p.name = "designed";
  p.defaults.settle_s = t.settle_s;
  PlanPosition pos;
  for (int a = 0; a < base::kNumAxes; ++a)
    if (t.moves[a]) pos.angle_rad[a] = c.start[a] * 0.25 * kPi;
  pos.align_s = c.align_share * D;
  for (size_t k = 0; k < c.turns.size(); ++k) {
    const Turn& tu = c.turns[k];
    PlanRotation r;
    r.axis = tu.axis;
    r.angle_rad = tu.quarters * 0.5 * kPi;
    r.rate_radps = std::max(kMinPlanRateRadps,
                            t.rig.axes[tu.axis].max_rate_radps * std::pow(0.5, 0.5 * c.rate_level));
    r.accel_radps2 = t.rig.axes[tu.axis].max_accel_radps2;
    r.dwell_s = (c.share.empty() ? 1.0 : c.share[k]) * D;
    pos.rotations.push_back(r);
  }
  p.positions.push_back(pos);
  return p;
}

/// A template plan (its own geometry) with every window set to D.
Plan scaled_template(Plan p, const DesignTable& t, double D, double rate_radps) {
  p.defaults = PlanDefaults{};
  p.defaults.settle_s = t.settle_s;
  for (PlanPosition& pos : p.positions) {
    if (!pos.rotations.empty()) pos.align_s = D;
    for (PlanRotation& r : pos.rotations) {
      r.rate_radps = std::min(rate_radps, t.rig.axes[r.axis].max_rate_radps);
      r.accel_radps2 = t.rig.axes[r.axis].max_accel_radps2;
      r.dwell_s = D;
    }
  }
  return p;
}

/// Smallest window of a plan (s).
double min_window(const Plan& p) {
  double m = kInf;
  for (const PlanPosition& pos : p.positions) {
    if (!pos.rotations.empty() && pos.align_s) m = std::min(m, *pos.align_s);
    for (const PlanRotation& r : pos.rotations)
      if (r.dwell_s) m = std::min(m, *r.dwell_s);
  }
  return m;
}

PlanTiming design_timing(const DesignTable& t) {
  PlanTiming tm;
  tm.settle_s = t.settle_s;
  return tm;
}

struct Candidate {
  double objective = kInf;
  double duration_s = 0;
  Plan plan;
};

class Evaluator {
 public:
  Evaluator(const DesignTable& t, const DesignOptions& o) : t_(t), o_(o) { opt_.terms = o.terms; }
  /// The plan of `of` scaled to fill the budget, and its objective (inf
  /// when it does not fit the budget or the table, or leaves a term
  /// unobservable).
  Candidate evaluate(const PlanOfScale& of) {
    ++evaluations;
    Candidate c;
    const double e1 = duration(of(10.0)), e2 = duration(of(20.0));
    const double slope = (e2 - e1) / 10.0, fixed = e1 - 10.0 * slope;
    if (!(slope > 0)) return c;
    const double D = (o_.budget_s - fixed) / slope;
    c.plan = of(D);
    if (!(D > 0) || min_window(c.plan) < kMinWindowS || !plan_fits_table(c.plan, t_)) return c;
    const NominalTrajectory traj(c.plan, design_timing(t_), t_.rig);
    c.duration_s = traj.end_s();
    const PlanCovariance pc = predict_plan_covariance(o_.method, traj, o_.q, opt_);
    if (!pc.observable()) return c;
    c.objective = o_.objective == DesignObjective::worst ? design_worst_normalised(pc, o_.targets)
                                                         : design_log_det(pc, o_.targets);
    return c;
  }
  /// Duration of the plan at the shortest windows, and whether it is observable.
  std::pair<double, bool> shortest(const PlanOfScale& of) {
    const Plan p = of(kMinWindowS);
    if (!plan_fits_table(p, t_)) return {kInf, false};
    const NominalTrajectory traj(p, design_timing(t_), t_.rig);
    return {traj.end_s(), predict_plan_covariance(o_.method, traj, o_.q, opt_).observable()};
  }
  int evaluations = 0;

 private:
  double duration(const Plan& p) const {
    return NominalTrajectory(p, design_timing(t_), t_.rig).end_s();
  }
  const DesignTable& t_;
  const DesignOptions& o_;
  PlanCovarianceOptions opt_;
};

std::vector<int> moving_axes(const DesignTable& t) {
  std::vector<int> m;
  for (int a = 0; a < base::kNumAxes; ++a)
    if (t.moves[a]) m.push_back(a);
  return m;
}

Chain structured_chain(int K, const std::vector<int>& axes) {
  Chain c;
  const int n = static_cast<int>(axes.size());
  for (int k = 0; k < K; ++k) {
    // Each axis twice in a row, the sense reversed every second cycle.
    const int cycle = k / (2 * n);
    c.turns.push_back(Turn{axes[(k / 2) % n], cycle % 2 == 0 ? 1 : -1});
  }
  c.share.assign(K, 1.0);
  return c;
}

Chain random_chain(int K, const std::vector<int>& axes, std::mt19937_64& rng) {
  Chain c;
  std::uniform_int_distribution<int> ax(0, static_cast<int>(axes.size()) - 1), coin(0, 1),
      start(0, 7), size(0, 3), level(0, kMaxRateLevel);
  c.rate_level = level(rng);
  for (int a : axes) c.start[a] = start(rng);
  for (int k = 0; k < K; ++k)
    c.turns.push_back(Turn{axes[ax(rng)], (coin(rng) ? 1 : -1) * (size(rng) == 0 ? 2 : 1)});
  c.share.assign(K, 1.0);
  return c;
}

void mutate(Chain& c, const std::vector<int>& axes, std::mt19937_64& rng) {
  const int K = static_cast<int>(c.turns.size());
  std::uniform_int_distribution<int> kind(0, 6), pick(0, K - 1),
      ax(0, static_cast<int>(axes.size()) - 1), coin(0, 1);
  switch (kind(rng)) {
    case 0: {
      Turn& t = c.turns[pick(rng)];
      int a = t.axis;
      while (axes.size() > 1 && a == t.axis) a = axes[ax(rng)];
      t.axis = a;
      break;
    }
    case 1:
      c.turns[pick(rng)].quarters *= -1;
      break;
    case 2: {
      Turn& t = c.turns[pick(rng)];
      t.quarters = std::abs(t.quarters) == 1 ? 2 * t.quarters : t.quarters / 2;
      break;
    }
    case 3: {
      int& s = c.start[axes[ax(rng)]];
      s = (s + (coin(rng) ? 1 : 7)) % 8;
      break;
    }
    case 4:
      std::swap(c.turns[pick(rng)], c.turns[pick(rng)]);
      break;
    case 5:
      c.rate_level =
          std::clamp(c.rate_level + (coin(rng) ? 1 : -1) * (1 + coin(rng)), 0, kMaxRateLevel);
      break;
    default: {
      double& s = coin(rng) ? c.share[pick(rng)] : c.align_share;
      s = std::clamp(s * (coin(rng) ? 1.5 : 1.0 / 1.5), 0.25, 4.0);
      break;
    }
  }
}

}  // namespace

std::string design_objective_name(DesignObjective o) {
  return o == DesignObjective::d_optimal ? "d-optimal" : "worst";
}

DesignObjective parse_design_objective(const std::string& text) {
  if (text == "worst") return DesignObjective::worst;
  if (text == "d-optimal") return DesignObjective::d_optimal;
  throw InputError("--objective: unknown objective '" + text + "'; use worst or d-optimal");
}

double design_worst_normalised(const PlanCovariance& c, const TermVec& targets) {
  double w = 0;
  for (int i : c.estimated) w = std::max(w, c.sigma[i] / targets[i]);
  return w;
}

double design_log_det(const PlanCovariance& c, const TermVec& targets) {
  const int m = static_cast<int>(c.estimated.size());
  Eigen::VectorXd inv(m);
  for (int a = 0; a < m; ++a) inv[a] = 1.0 / targets[c.estimated[a]];
  const Eigen::MatrixXd N = inv.asDiagonal() * c.covariance * inv.asDiagonal();
  const Eigen::LLT<Eigen::MatrixXd> llt(N);
  if (llt.info() != Eigen::Success) return kInf;
  return 2.0 * llt.matrixL().toDenseMatrix().diagonal().array().log().sum();
}

bool plan_fits_table(const Plan& plan, const DesignTable& table) {
  std::array<double, base::kNumAxes> angle{};
  auto ok = [&](int a) {
    return !table.cable_wrap_rad[a] || std::abs(angle[a]) <= *table.cable_wrap_rad[a] + 1e-9;
  };
  for (const PlanPosition& pos : plan.positions) {
    for (int a = 0; a < base::kNumAxes; ++a) {
      if (!pos.angle_rad[a]) continue;
      if (!table.moves[a] && std::abs(*pos.angle_rad[a] - angle[a]) > 1e-12) return false;
      // A cable-wrapped axis goes to the absolute angle (soft-limited); slip
      // rings the short way (the angle itself does not matter).
      angle[a] = table.cable_wrap_rad[a] ? *pos.angle_rad[a] : 0.0;
      if (!ok(a)) return false;
    }
    for (const PlanRotation& r : pos.rotations) {
      if (!table.moves[r.axis]) return false;
      if (r.rate_radps > table.rig.axes[r.axis].max_rate_radps * (1 + 1e-12)) return false;
      if (table.cable_wrap_rad[r.axis]) angle[r.axis] += r.angle_rad;
      if (!ok(r.axis)) return false;
    }
  }
  return true;
}

Plan psins_style_plan() {
  Plan p;
  p.name = "psins-style-19";
  p.defaults.align_s = 20;
  p.defaults.dwell_s = 20;
  p.defaults.rate_radps = 10 * kDeg;
  p.defaults.accel_radps2 = 10 * kDeg;
  PlanPosition pos;
  pos.angle_rad = {0.0, 0.0, 0.0};
  const int order[3] = {base::Axis::inner, base::Axis::middle, base::Axis::outer};
  for (int k = 0; k < 18; ++k) {
    PlanRotation r;
    r.axis = order[k % 3];
    r.angle_rad = k < 9 ? 0.5 * kPi : -0.5 * kPi;
    r.rate_radps = 0;
    r.accel_radps2 = 0;
    pos.rotations.push_back(r);
  }
  p.positions.push_back(pos);
  return p;
}

DesignResult design_plan(const DesignTable& table, const DesignOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<int> axes = moving_axes(table);
  if (axes.size() < 2)
    throw InputError("the table lets " + std::to_string(axes.size()) +
                     " axis move; the terms need turns about two axes");
  for (int i : opt.terms.indices())
    if (!(opt.targets[i] > 0))
      throw InputError("no target for " + std::string(kTermNames[i]) + "; give one in --targets");
  std::mutex mu;
  auto progress = [&](const std::string& s) {
    if (!opt.progress) return;
    std::lock_guard<std::mutex> lock(mu);
    opt.progress(s);
  };

  // Chain lengths to try: a step takes at least two windows' worth of time
  // once (dwell, which is the next alignment) plus its turn.
  std::vector<int> lengths;
  for (int K : {6, 8, 10, 12, 16, 20, 24, 32, 40, 48, 64, 80})
    if (opt.method == PlanMethod::kalman || 3 * K >= opt.terms.size()) lengths.push_back(K);
  const int n = static_cast<int>(lengths.size());
  std::vector<Candidate> best(n);
  std::vector<Chain> best_chain(n);
  std::vector<int> evals(n, 0);
  // Hill climbing from `cur` (objective `cur_c`) with `rng`.
  auto climb = [&](Evaluator& ev, std::mt19937_64& rng, Chain& cur, Candidate& cur_c, int count) {
    if (!std::isfinite(cur_c.objective)) return;
    for (int it = 0; it < count; ++it) {
      Chain c = cur;
      mutate(c, axes, rng);
      Candidate cc = ev.evaluate([&](double D) { return chain_plan(c, table, D); });
      if (cc.objective < cur_c.objective) {
        cur = std::move(c);
        cur_c = std::move(cc);
      }
    }
  };
  std::atomic<int> next{0};
  auto worker = [&] {
    for (int i; (i = next.fetch_add(1)) < n;) {
      const int K = lengths[i];
      Evaluator ev(table, opt);
      std::mt19937_64 rng(opt.seed * 1000003ull + static_cast<uint64_t>(K));
      auto eval_chain = [&](const Chain& c) {
        return ev.evaluate([&](double D) { return chain_plan(c, table, D); });
      };
      Chain cur = structured_chain(K, axes);
      Candidate cur_c = eval_chain(cur);
      {
        Chain slow = cur;  // the same at about 1/6 of the rate limit
        slow.rate_level = 5;
        Candidate sc = eval_chain(slow);
        if (sc.objective < cur_c.objective) {
          cur = slow;
          cur_c = sc;
        }
      }
      for (int r = 0; r < 4; ++r) {
        Chain c = random_chain(K, axes, rng);
        Candidate cc = eval_chain(c);
        if (!std::isfinite(cc.objective) && c.rate_level > 0) {
          // Too slow for the budget (long chains): the same turns at the rate limit.
          c.rate_level = 0;
          cc = eval_chain(c);
        }
        if (cc.objective < cur_c.objective) {
          cur = c;
          cur_c = cc;
        }
      }
      climb(ev, rng, cur, cur_c, opt.iterations);
      evals[i] = ev.evaluations;
      progress("design: " + std::to_string(K) + " turns: " +
               (std::isfinite(cur_c.objective)
                    ? "objective " + fmt("%.4g", cur_c.objective) + " (" +
                          std::to_string(ev.evaluations) + " plans)"
                    : std::string("no observable plan in the budget")));
      best[i] = std::move(cur_c);
      best_chain[i] = std::move(cur);
    }
  };
  const int threads = std::clamp(
      opt.threads > 0 ? opt.threads : static_cast<int>(std::thread::hardware_concurrency()), 1, 2);
  auto run_pool = [&](const std::function<void()>& w) {
    next = 0;
    std::vector<std::thread> pool;
    for (int k = 1; k < threads; ++k) pool.emplace_back(w);
    w();
    for (auto& th : pool) th.join();
  };
  run_pool(worker);
  // Polish: the two best lengths climb twice as long again, each with a
  // generator of its own (seed, K, stage 2).
  {
    std::vector<int> order(n);
    for (int i = 0; i < n; ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(),
                     [&](int a, int b) { return best[a].objective < best[b].objective; });
    const int top = std::min(2, n);
    run_pool([&] {
      for (int j; (j = next.fetch_add(1)) < top;) {
        const int i = order[j];
        if (!std::isfinite(best[i].objective)) continue;
        Evaluator ev(table, opt);
        std::mt19937_64 rng(opt.seed * 1000003ull + static_cast<uint64_t>(lengths[i]) + 7777777ull);
        const double before = best[i].objective;
        climb(ev, rng, best_chain[i], best[i], 2 * opt.iterations);
        evals[i] += ev.evaluations;
        progress("design: polish " + std::to_string(lengths[i]) + " turns: objective " +
                 fmt("%.4g", before) + " -> " + fmt("%.4g", best[i].objective));
      }
    });
  }

  DesignResult res;
  Candidate chosen;
  for (int i = 0; i < n; ++i) {
    res.evaluations += evals[i];
    if (best[i].objective < chosen.objective) {
      chosen = best[i];
      res.structure = "one position, a chain of " + std::to_string(lengths[i]) + " turns";
    }
  }
  // The templates, windows scaled to the budget.
  Evaluator ev(table, opt);
  {
    const Plan paper = equal_interval_plan();
    const Plan psins = psins_style_plan();
    struct T {
      const Plan* p;
      const char* what;
    };
    for (const T& t : {T{&paper, "the paper's four-position geometry"},
                       T{&psins, "the PSINS-style 19-position chain"}}) {
      for (double rate : {1.0 * kDeg, 5.0 * kDeg, 20.0 * kDeg}) {
        Candidate c = ev.evaluate([&](double D) { return scaled_template(*t.p, table, D, rate); });
        if (c.objective < chosen.objective) {
          chosen = std::move(c);
          res.structure = t.what;
        }
      }
    }
  }
  res.evaluations += ev.evaluations;
  if (!std::isfinite(chosen.objective)) {
    // What the shortest observable candidate would need.
    double need = kInf;
    for (int K : lengths) {
      const Chain c = structured_chain(K, axes);
      const auto [d, obs] = ev.shortest([&](double D) { return chain_plan(c, table, D); });
      if (obs) need = std::min(need, d);
    }
    {
      const Plan paper = equal_interval_plan();
      const auto [d, obs] =
          ev.shortest([&](double D) { return scaled_template(paper, table, D, 20 * kDeg); });
      if (obs) need = std::min(need, d);
    }
    if (!std::isfinite(need))
      throw InputError("no plan the search tried observes every term of " + opt.terms.str() +
                       " on this table with --method " + plan_method_name(opt.method) +
                       "; allow a third axis to move or drop terms");
    throw InputError("--budget " + minutes(opt.budget_s) +
                     " is too short for any observable plan: the shortest found takes " +
                     minutes(need) + " (" + minutes(need - opt.budget_s) + " more)");
  }
  res.plan = chosen.plan;
  const NominalTrajectory traj(res.plan, design_timing(table), table.rig);
  PlanCovarianceOptions po;
  po.terms = opt.terms;
  res.covariance = predict_plan_covariance(opt.method, traj, opt.q, po);
  if (!res.covariance.observable())
    throw InputError("internal: the chosen plan is not observable; nothing written");
  res.objective = chosen.objective;
  res.worst_normalised = design_worst_normalised(res.covariance, opt.targets);
  res.geometric_normalised = std::exp(design_log_det(res.covariance, opt.targets) /
                                      (2.0 * static_cast<double>(res.covariance.estimated.size())));
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace rig
