// Fast predicted covariance of a plan; see plan_covariance.h and
// calib/README.md "Predicted covariance of a plan".
#include "rig/calib/plan_covariance.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>

#include "rig/calib/alignment.h"
#include "rig/calib/kalman_covariance.h"
#include "rig/calib/kalman_solver.h"
#include "rig/calib/least_squares.h"
#include "rig/calib/step_observation.h"
#include "rig/calib/systematic_solver.h"

namespace rig {
namespace {

using Mat6 = Eigen::Matrix<double, 6, 6>;
using Mat6x3 = Eigen::Matrix<double, 6, 3>;
using Mat3x6 = Eigen::Matrix<double, 3, 6>;

/// Terms of the Earth-rate series over a dwell: (w_ie T)^8 / 8! < 1e-17
/// for dwells up to a day.
constexpr int kSeries = 9;
/// Gauss-Legendre nodes for the dwell's noise integral (exact to degree 19;
/// the integrand is a polynomial of degree <= 10 to the series' precision).
constexpr int kGaussNodes = 10;

/// The dwell fit's slope functional in the continuous limit (the fit points
/// are every sample, dense): with tau = t / T, Y2 = (1/T) int_0^1 rho(tau)
/// v(T tau) dtau, rho = -36 + 192 tau - 180 tau^2 (row 1 of the inverse Gram
/// matrix of 1, tau, tau^2 on [0, 1]). ell(k) = int rho tau^k.
double ell(int k) {
  return -36.0 / (k + 1) + 192.0 / (k + 2) - 180.0 / (k + 3);
}
/// int_s^1 rho(tau) (tau - s)^j dtau.
double rho_moment(int j, double s) {
  const double h = 1.0 - s;
  const double c0 = -36.0 + 192.0 * s - 180.0 * s * s, c1 = 192.0 - 360.0 * s, c2 = -180.0;
  return c0 * std::pow(h, j + 1) / (j + 1) + c1 * std::pow(h, j + 2) / (j + 2) +
         c2 * std::pow(h, j + 3) / (j + 3);
}

struct GaussLegendre {
  std::array<double, kGaussNodes> x{}, w{};  ///< on [0, 1], weights summing to 1
};
const GaussLegendre& gauss_legendre() {
  static const GaussLegendre g = [] {
    GaussLegendre r;
    const int n = kGaussNodes;
    for (int i = 0; i < n; ++i) {
      double z = std::cos(kPi * (i + 0.75) / (n + 0.5)), dp = 0;
      for (int it = 0; it < 100; ++it) {
        double p0 = 1, p1 = z;
        for (int k = 2; k <= n; ++k) {
          const double p2 = ((2 * k - 1) * z * p1 - (k - 1) * p0) / k;
          p0 = p1;
          p1 = p2;
        }
        dp = n * (z * p1 - p0) / (z * z - 1);
        const double dz = p1 / dp;
        z -= dz;
        if (std::abs(dz) < 1e-16) break;
      }
      r.x[n - 1 - i] = 0.5 * (1 + z);
      r.w[n - 1 - i] = 1.0 / ((1 - z * z) * dp * dp);  // 2 / (...) on [-1, 1], halved
    }
    return r;
  }();
  return g;
}

/// The trajectory at one time.
struct State {
  Mat3 C;  ///< C_bn
  Vec3 w;  ///< w_ib_b (rad/s)
  Vec3 f;  ///< f_b (m/s^2)
};
/// One block: its ends' states and its mean rate and force (Simpson's rule
/// on the ends and the middle, exact to O(d^5) inside a smooth piece of the
/// profile: the blocks never straddle a breakpoint).
struct BlockState {
  double t0, t1;
  State s0, s1;
  Vec3 w_b, f_b;  ///< block means
};

State state_of(const NominalTrajectory& traj, double t) {
  State s;
  traj.state_at(t, s.C, s.w, s.f);
  return s;
}

/// Splits [t0, t1] at the trajectory's breakpoints, then each piece into
/// equal blocks no longer than max_s (max_static_s at rest) and turning no
/// more than max_turn_rad; calls f(BlockState) for each block in order.
template <class Fn>
void for_each_block(const NominalTrajectory& traj, double t0, double t1, double max_s,
                    double max_static_s, double max_turn_rad, Fn&& f) {
  std::vector<double> cuts = traj.breakpoints(t0, t1);
  cuts.insert(cuts.begin(), t0);
  cuts.push_back(t1);
  BlockState b;
  b.s1 = state_of(traj, t0);
  for (size_t i = 0; i + 1 < cuts.size(); ++i) {
    const double ta = cuts[i], tb = cuts[i + 1];
    if (!(tb > ta)) continue;
    bool still = true;
    for (const AxisTimeline& ax : traj.timelines())
      still = still && ax.at(0.5 * (ta + tb)).is_static();
    double turn = 0;
    if (!still) turn = (traj.angles_at(tb) - traj.angles_at(ta)).cwiseAbs().sum();
    const double len_max = still ? max_static_s : max_s;
    const int n = std::max({1, static_cast<int>(std::ceil((tb - ta) / len_max - 1e-9)),
                            static_cast<int>(std::ceil(turn / max_turn_rad - 1e-9))});
    for (int k = 0; k < n; ++k) {
      b.t0 = k == 0 ? ta : b.t1;
      b.t1 = k + 1 == n ? tb : ta + (tb - ta) * (k + 1) / n;
      b.s0 = b.s1;
      b.s1 = state_of(traj, b.t1);
      if (still) {
        b.w_b = 0.5 * (b.s0.w + b.s1.w);
        b.f_b = 0.5 * (b.s0.f + b.s1.f);
      } else {
        const State m = state_of(traj, 0.5 * (b.t0 + b.t1));
        b.w_b = (b.s0.w + 4.0 * m.w + b.s1.w) / 6.0;
        b.f_b = (b.s0.f + 4.0 * m.f + b.s1.f) / 6.0;
      }
      f(static_cast<const BlockState&>(b));
    }
  }
}

/// One step of the slope method: Phi (3 x 40) and its noise influences.
void observe_nominal_step(const NominalTrajectory& traj, const StepWindow& w,
                          const PlanCovarianceOptions& opt, StepObservation& out) {
  const Site& site = traj.rig().info.site;
  const std::string name = "plan step " + std::to_string(w.step);
  const StepOptions so;
  const double Ta = w.rotate_start_s - w.align_start_s, T = w.dwell_end_s - w.rotate_end_s;
  if (Ta < so.min_align_s)
    throw InputError(name + ": alignment window of " + std::to_string(Ta) + " s, at least " +
                     std::to_string(so.min_align_s) + " s needed; lengthen it");
  if (T < so.min_dwell_s)
    throw InputError(name + ": dwell of " + std::to_string(T) + " s, at least " +
                     std::to_string(so.min_dwell_s) + " s needed; lengthen it");
  out.step = w.step;
  const Mat3 W = skew(site.w_ie_n());
  const Mat3 I3 = Mat3::Identity();

  // 1. Alignment: static, the window's attitude and means.
  AlignmentResult al;
  traj.state_at(0.5 * (w.align_start_s + w.rotate_start_s), al.C_bn, al.w_ib_b, al.f_b);
  al.duration_s = Ta;
  const AlignmentErrorMaps am = alignment_error_maps(al, site);
  Mat3xT S_phi;
  {
    const Mat6xT Ja = term_jacobian(al.w_ib_b, Vec3::Zero(), al.f_b, Vec3::Zero());
    S_phi = am.M_w * Ja.topRows<3>() + am.M_f * Ja.bottomRows<3>();
  }
  Mat3xT S_v = Mat3xT::Zero();

  // 2. Rotation (and the settle), in blocks, as observe_step.
  struct Block {
    double t0, t1;
    Mat3 C, F;
  };
  std::vector<Block> blocks;
  Vec3 prev_w_b = al.w_ib_b, prev_f_b = al.f_b;
  double prev_d = 0;
  for_each_block(
      traj, w.rotate_start_s, w.rotate_end_s, opt.rotation_block_s, opt.rotation_block_s,
      opt.rotation_block_turn_rad, [&](const BlockState& bs) {
        const double a = bs.t0, b = bs.t1, d = b - a;
        const Mat3& C0 = bs.s0.C;
        const Mat3& C1 = bs.s1.C;
        const Vec3& w_b = bs.w_b;
        const Vec3& f_b = bs.f_b;
        const double dtd = prev_d > 0 ? 0.5 * (d + prev_d) : d;
        const Mat6xT J = term_jacobian(w_b, (w_b - prev_w_b) / dtd, f_b, (f_b - prev_f_b) / dtd);
        prev_w_b = w_b;
        prev_f_b = f_b;
        prev_d = d;
        const Mat3 C = 0.5 * (C0 + C1);
        const Mat3 F = skew(C * f_b);
        const Mat3xT S_phi_new = S_phi + d * (-W * S_phi - C * J.topRows<3>());
        S_v += d * (F * (0.5 * (S_phi + S_phi_new)) + C * J.bottomRows<3>() - 2.0 * W * S_v);
        S_phi = S_phi_new;
        blocks.push_back(Block{a, b, C, F});
      });

  // 3. Dwell, closed form: x = [phi; dv], x' = A x + Bu dk with constant A
  //    (attitude at rest), x(t) = sum_k X_k t^k; Y2 = sum_k L_k X_k,v.
  Mat3 C;
  Vec3 w_b, f_b;
  traj.state_at(0.5 * (w.rotate_end_s + w.dwell_end_s), C, w_b, f_b);
  out.C_bn_dwell = C;
  const Mat3 F = skew(C * f_b);
  Mat6 A = Mat6::Zero();
  A.topLeftCorner<3, 3>() = -W;
  A.bottomLeftCorner<3, 3>() = F;
  A.bottomRightCorner<3, 3>() = -2.0 * W;
  const Mat6xT J = term_jacobian(w_b, Vec3::Zero(), f_b, Vec3::Zero());
  Mat6xT X;
  X << S_phi, S_v;
  Mat6xT Bu;
  Bu << -C * J.topRows<3>(), C * J.bottomRows<3>();
  Mat3xT Phi = Mat3xT::Zero();
  std::array<Mat6, kSeries + 1> Ap;  // A^k / k!
  Ap[0] = Mat6::Identity();
  for (int k = 1; k <= kSeries; ++k) Ap[k] = A * Ap[k - 1] / k;
  Mat3x6 Lambda = Mat3x6::Zero();  // dY2 / dx(dwell start)
  {
    Mat6xT Xk = A * X + Bu;  // X_1
    for (int k = 1; k <= kSeries; ++k) {
      const double L = std::pow(T, k - 1) * ell(k);
      Phi += L * Xk.bottomRows<3>();
      Lambda += L * Ap[k].bottomRows<3>();
      Xk = (A * Xk / (k + 1)).eval();
    }
  }
  out.Phi = Phi.leftCols<kNumParams>();
  out.Phi_ext = Phi.rightCols<kNumTerms - kNumParams>();

  // 4. Noise influences: the alignment piece, the rotation blocks (adjoint
  //    from Lambda), the dwell at Gauss-Legendre nodes (pieces tiling it).
  Mat6 Bn = Mat6::Zero();
  Bn.topLeftCorner<3, 3>() = -C;
  Bn.bottomRightCorner<3, 3>() = C;
  const GaussLegendre& gl = gauss_legendre();
  std::vector<NoiseInfluence> dwell;
  double cum = 0;
  for (int i = 0; i < kGaussNodes; ++i) {
    Mat3x6 G = Mat3x6::Zero();
    for (int j = 0; j <= kSeries; ++j)
      G += std::pow(T, j - 1) * rho_moment(j, gl.x[i]) * Ap[j].bottomRows<3>();
    const double a = w.rotate_end_s + T * cum;
    cum += gl.w[i];
    const double b = i + 1 == kGaussNodes ? w.dwell_end_s : w.rotate_end_s + T * cum;
    dwell.push_back(NoiseInfluence{a, b, G * Bn});
  }
  std::vector<NoiseInfluence> rot;
  Mat6x3 lambda = Lambda.transpose();
  for (size_t b = blocks.size(); b-- > 0;) {
    const Block& k = blocks[b];
    const double d = k.t1 - k.t0;
    Mat6 Ab = Mat6::Zero(), B = Mat6::Zero();
    Ab.topLeftCorner<3, 3>() = I3 - d * W;
    Ab.bottomLeftCorner<3, 3>() = d * k.F * (I3 - 0.5 * d * W);
    Ab.bottomRightCorner<3, 3>() = I3 - 2.0 * d * W;
    B.topLeftCorner<3, 3>() = -k.C;
    B.bottomLeftCorner<3, 3>() = -0.5 * d * k.F * k.C;
    B.bottomRightCorner<3, 3>() = k.C;
    rot.push_back(NoiseInfluence{k.t0, k.t1, lambda.transpose() * B});
    lambda = (Ab.transpose() * lambda).eval();
  }
  Eigen::Matrix<double, 3, 6> M;
  M << am.M_w, am.M_f;
  out.noise.clear();
  out.noise.reserve(1 + rot.size() + dwell.size());
  out.noise.push_back(
      NoiseInfluence{w.align_start_s, w.rotate_start_s, lambda.topRows<3>().transpose() * M / Ta});
  out.noise.insert(out.noise.end(), rot.rbegin(), rot.rend());
  out.noise.insert(out.noise.end(), dwell.begin(), dwell.end());
}

/// The covariance's common part: rank, condition, null space and sigma from
/// a least-squares result over the estimated terms.
void fill_from(PlanCovariance& pc, const std::vector<int>& estimated, int rank, double condition,
               const std::vector<int>& unobservable_cols, const Eigen::MatrixXd& cov) {
  pc.estimated = estimated;
  pc.rank = rank;
  pc.condition = condition;
  pc.unobservable.clear();
  for (int c : unobservable_cols) pc.unobservable.push_back(estimated[c]);
  pc.covariance = cov;
  pc.sigma.setZero();
  for (size_t c = 0; c < estimated.size(); ++c)
    pc.sigma[estimated[c]] = std::sqrt(std::max(0.0, cov(c, c)));
}

/// The filter's covariance with N parameter states, the terms `idx`
/// (TermVec indices, at most N of them: the states beyond idx.size() have
/// zero columns of B, so they never couple), returned over all terms (zero
/// outside idx).
template <int N>
TermMat kalman_covariance_n(const NominalTrajectory& traj, const NoiseDensities& q,
                            const TermVec& prior_all, const std::vector<int>& idx,
                            const PlanCovarianceOptions& opt) {
  using Mat6xK = Eigen::Matrix<double, 6, N>;
  using MatK = Eigen::Matrix<double, N, N>;
  const int n = static_cast<int>(idx.size());
  Eigen::Matrix<double, N, 1> prior = Eigen::Matrix<double, N, 1>::Ones();
  for (int c = 0; c < n; ++c) prior[c] = prior_all[idx[c]];
  const KalmanPassOptions& ko = opt.kalman;
  const Vec3 w_ie_n = traj.rig().info.site.w_ie_n();
  KalmanCovariance<N> cov(ko);
  const auto S0 = prior.asDiagonal();
  const double R = ko.velocity_sigma_mps * ko.velocity_sigma_mps;
  // A block turning faster than this is in motion (the Earth rate is 7e-5).
  constexpr double kMovingRate = 1e-3;  // rad/s
  // ... and at a constant rate when its rate changes slower than this (the
  // Earth rate's turn in the body frame is ~3e-5 rad/s^2 at 20 deg/s).
  constexpr double kCruiseAccel = 1e-3;  // rad/s^2
  const bool lever = opt.terms.has(TermGroup::lever);
  double turn_since_update = 0;
  for_each_block(
      traj, traj.steps().front().align_start_s, traj.steps().back().dwell_end_s,
      opt.kalman_motion_block_s, opt.kalman_static_block_s,
      opt.terms.has(TermGroup::gsens)
          ? std::min(opt.kalman_block_turn_rad, opt.kalman_block_turn_gsens_rad)
          : opt.kalman_block_turn_rad,
      [&](const BlockState& bs) {
        const double d = bs.t1 - bs.t0;
        const Mat3& C0 = bs.s0.C;
        const Mat3& C1 = bs.s1.C;
        const Mat3 C_mid = 0.5 * (C0 + C1);
        const Vec3& w_b = bs.w_b;
        const Vec3& f_b = bs.f_b;
        const Vec3 wdot_b = (bs.s1.w - bs.s0.w) / d;
        const Vec3 fdot_b = -(w_b - C_mid.transpose() * w_ie_n).cross(f_b);
        const KalmanBlockModel m = kalman_block_model(C0, C1, w_b, f_b, w_ie_n, d, wdot_b, fdot_b);
        Mat6xK B = Mat6xK::Zero();
        for (int c = 0; c < n; ++c) B.col(c) = m.B.col(idx[c]) * prior[c];
        cov.propagate(m.A, B, C_mid, q, d);
        // Zero-velocity update: at rest every block, in motion once the
        // table has turned kalman_update_turn_rad (the N x N work is all in
        // the update); with lever arms also every block while the rate
        // changes (their tangential pulses).
        const double rate = w_b.norm();
        const bool cruise = rate > kMovingRate &&
                            (!lever || (bs.s1.w - bs.s0.w).norm() < kCruiseAccel * d);
        turn_since_update += rate * d;
        if (cruise && turn_since_update < opt.kalman_update_turn_rad) return;
        turn_since_update = 0;
        Eigen::Matrix<double, 6, 3> Kx;
        Eigen::Matrix<double, N, 3> Kk;
        cov.update(cov.innovation_covariance(R).inverse(), R, Kx, Kk);
      });
  const MatK Pk = S0 * cov.Pkk * S0;
  TermMat P = TermMat::Zero();
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) P(idx[a], idx[b]) = Pk(a, b);
  return P;
}

}  // namespace

std::string plan_method_name(PlanMethod m) {
  return m == PlanMethod::kalman ? "kalman" : "systematic";
}

PlanMethod parse_plan_method(const std::string& text) {
  if (text == "systematic") return PlanMethod::systematic;
  if (text == "kalman") return PlanMethod::kalman;
  throw InputError("--method: unknown method '" + text + "'; use systematic or kalman");
}

std::vector<StepObservation> nominal_step_observations(const NominalTrajectory& traj,
                                                       const PlanCovarianceOptions& opt) {
  std::vector<StepObservation> steps(traj.steps().size());
  for (size_t k = 0; k < steps.size(); ++k)
    observe_nominal_step(traj, traj.steps()[k], opt, steps[k]);
  return steps;
}

PlanCovariance predict_systematic(const NominalTrajectory& traj, const NoiseDensities& q,
                                  const PlanCovarianceOptions& opt) {
  if (opt.terms.has(TermGroup::lever) || opt.terms.has(TermGroup::tGA))
    throw InputError("term set " + opt.terms.str() +
                     ": the slope method does not observe lever or tGA (they act only while "
                     "the table turns); drop them or use --method kalman");
  PlanCovariance pc;
  pc.method = PlanMethod::systematic;
  pc.terms = opt.terms;
  pc.duration_s = traj.end_s();
  const std::vector<StepObservation> steps = nominal_step_observations(traj, opt);
  const std::vector<int> estimated = opt.terms.indices();
  Eigen::MatrixXd Phi;
  Eigen::VectorXd unused;
  stack_observations(steps, estimated, Phi, unused);
  Eigen::MatrixXd R = y2_noise_covariance(steps, q);
  const double ridge = 1e-12 * R.trace() / R.rows() + 1e-30;
  R.diagonal().array() += ridge;
  const Eigen::LLT<Eigen::MatrixXd> llt(R);
  const LeastSquaresResult ls =
      solve_least_squares(llt.matrixL().solve(Phi), Eigen::VectorXd::Zero(Phi.rows()));
  fill_from(pc, estimated, ls.rank, ls.condition, ls.unobservable, ls.cov_unit);
  return pc;
}

PlanCovariance predict_kalman(const NominalTrajectory& traj, const NoiseDensities& q,
                              const PlanCovarianceOptions& opt) {
  PlanCovariance pc;
  pc.method = PlanMethod::kalman;
  pc.terms = opt.terms;
  pc.duration_s = traj.end_s();
  const TermVec prior = kalman_default_prior_sigma(opt.terms);
  // The set propagated with the fewest states of these that hold it (the
  // states beyond the set left uncoupled): core 21, core+Ka2 24, 30 (e.g.
  // core+gsens), 31 (core+Ka2+lever+tGA), 33 (core+Ka2+gsens), 40.
  const std::vector<int> idx = opt.terms.indices();
  const size_t n = idx.size();
  const TermMat P = n <= 21   ? kalman_covariance_n<21>(traj, q, prior, idx, opt)
                    : n <= 24 ? kalman_covariance_n<24>(traj, q, prior, idx, opt)
                    : n <= 30 ? kalman_covariance_n<30>(traj, q, prior, idx, opt)
                    : n <= 31 ? kalman_covariance_n<31>(traj, q, prior, idx, opt)
                    : n <= 33 ? kalman_covariance_n<33>(traj, q, prior, idx, opt)
                              : kalman_covariance_n<kNumTerms>(traj, q, prior, idx, opt);
  const Observability o = observability_of(P, prior);
  const std::vector<int> estimated = opt.terms.indices();
  const int m = static_cast<int>(estimated.size());
  Eigen::MatrixXd Pe(m, m);
  Eigen::VectorXd pr(m);
  for (int a = 0; a < m; ++a) {
    pr[a] = prior[estimated[a]];
    for (int b = 0; b < m; ++b) Pe(a, b) = P(estimated[a], estimated[b]);
  }
  Eigen::MatrixXd cov = Pe;
  if (o.unobservable.empty()) {
    // Fisher information = P^-1 - prior^-1, prior-whitened (cramer_rao_bound).
    const Eigen::VectorXd inv = pr.cwiseInverse();
    const Eigen::MatrixXd Mw = inv.asDiagonal() * Pe * inv.asDiagonal();
    const Eigen::MatrixXd info_w = Mw.inverse() - Eigen::MatrixXd::Identity(m, m);
    cov = pr.asDiagonal() * info_w.inverse() * pr.asDiagonal();
    cov = (0.5 * (cov + cov.transpose())).eval();
  }
  pc.estimated = estimated;
  pc.rank = o.rank;
  pc.condition = o.condition;
  pc.unobservable = o.unobservable;
  pc.covariance = cov;
  pc.sigma.setZero();
  for (int c = 0; c < m; ++c) pc.sigma[estimated[c]] = std::sqrt(std::max(0.0, cov(c, c)));
  return pc;
}

PlanCovariance predict_plan_covariance(PlanMethod method, const NominalTrajectory& traj,
                                       const NoiseDensities& q, const PlanCovarianceOptions& opt) {
  return method == PlanMethod::kalman ? predict_kalman(traj, q, opt)
                                      : predict_systematic(traj, q, opt);
}

}  // namespace rig
