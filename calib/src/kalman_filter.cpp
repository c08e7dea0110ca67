#include "rig/calib/kalman_filter.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "rig/calib/alignment.h"
#include "rig/calib/kalman_covariance.h"
#include "rig/calib/navigator.h"
#include "rig/calib/step_observation.h"

namespace rig {

namespace {
using Mat3xT = Eigen::Matrix<double, 3, kNumTerms>;

/// Index of the step a time belongs to: the first whose dwell ends at or
/// after t (the moves between steps count to the step they lead to).
class StepLocator {
 public:
  explicit StepLocator(const std::vector<StepWindow>& steps) : steps_(steps) {}
  size_t at(double t_s) {
    while (k_ + 1 < steps_.size() && t_s > steps_[k_].dwell_end_s + 1e-7) ++k_;
    return k_;
  }

 private:
  const std::vector<StepWindow>& steps_;
  size_t k_ = 0;
};
}  // namespace

TermVec kalman_default_prior_sigma(const TermSet& terms) {
  TermVec s = TermVec::Zero();
  for (int i = 0; i < kNumParams; ++i) {
    switch (param_kind(i)) {
      case ParamKind::scale_factor:
        s[i] = 1000 * kPpm;
        break;
      case ParamKind::misalignment:
        s[i] = 1000 * kArcsec;
        break;
      case ParamKind::accel_bias:
        s[i] = 10000 * kMicroG;
        break;
      case ParamKind::gyro_bias:
        s[i] = 10 * kDegPerHour;
        break;
    }
  }
  for (int i = kNumParams; i < kNumTerms; ++i) {
    if (!terms.contains(i)) continue;
    switch (term_group(i)) {
      case TermGroup::Ka2:
        s[i] = 1000 * kMicroGPerG2;
        break;
      case TermGroup::lever:
        s[i] = 0.1;
        break;
      case TermGroup::tGA:
        s[i] = 10e-3;
        break;
      case TermGroup::gsens:
        s[i] = 1000 * kDegPerHourPerG;
        break;
      case TermGroup::core:
        break;
    }
  }
  return s;
}

KalmanBlockModel kalman_block_model(const Mat3& C_start, const Mat3& C_end, const Vec3& w_b,
                                    const Vec3& f_b, const Vec3& w_ie_n, double d,
                                    const Vec3& wdot_b, const Vec3& fdot_b) {
  const Mat3 C_mid = 0.5 * (C_start + C_end);
  const Mat3 C_third = (2.0 * C_start + C_end) / 3.0;
  const Mat3 I3 = Mat3::Identity();
  const Mat3 W = skew(w_ie_n);
  const Mat3 F = skew(C_mid * f_b);
  Mat6xT J = term_jacobian(w_b, wdot_b, f_b, fdot_b);
  // Ka2 over the block: the mean of f_i^2 for f linear in time is the
  // square of the mean plus (d fdot_i)^2 / 12 (the rest is 2nd order).
  for (int i = 0; i < 3; ++i) J(3 + i, Ka2x + i) += d * d * fdot_b[i] * fdot_b[i] / 12.0;
  const Mat3xT CJg = C_mid * J.topRows<3>();
  KalmanBlockModel m;
  m.A.setZero();
  m.A.topLeftCorner<3, 3>() = I3 - d * W;
  m.A.bottomLeftCorner<3, 3>() = d * F * (I3 - 0.5 * d * W);
  m.A.bottomRightCorner<3, 3>() = I3 - 2.0 * d * W;
  m.B.topRows<3>() = -d * CJg;
  // The gyro rows at a third of the block, as C' (g-sensitivity: the
  // force there is f_b - d fdot_b / 6; the core rows do not depend on f).
  const Mat6xT J_third = term_jacobian(w_b, wdot_b, f_b - d / 6.0 * fdot_b, fdot_b);
  m.B.bottomRows<3>() =
      d * (C_mid * J.bottomRows<3>()) - 0.5 * d * d * F * (C_third * J_third.topRows<3>());
  // Ka2's column changes most over the block (2 f_i fdot_i): the integral
  // of C(t) J(t) for both linear in time adds (C1 - C0) dJ / 12.
  for (int i = 0; i < 3; ++i)
    m.B.block<3, 1>(3, Ka2x + i) +=
        d * (C_end - C_start).col(i) * (2.0 * f_b[i] * fdot_b[i] * d) / 12.0;
  return m;
}

namespace {
/// The pass with N parameter states: the first N terms (21: the core alone,
/// the 27-state filter; 40: every term, those with zero prior left out).
template <int N>
KalmanPass kalman_pass_n(const Run& run, const Compensator& comp, const NoiseDensities& q,
                         const TermVec& prior_sigma_all, const KalmanPassOptions& opt) {
  using Mat6xK = Eigen::Matrix<double, 6, N>;
  using VecK = Eigen::Matrix<double, N, 1>;
  const VecK prior_sigma = prior_sigma_all.template head<N>();
  if (run.steps.empty()) throw InputError("steps.csv: no steps; nothing to calibrate");
  const Site& site = run.info.site;
  const double t_first = first_prev_t(run);
  auto prev_t = [&](size_t i) { return i == 0 ? t_first : run.imu[i - 1].t_s; };
  const StepWindow& w0 = run.steps.front();
  const std::string first = "steps.csv: step " + std::to_string(w0.step);
  const SampleRange all =
      samples_inside(run.imu, t_first, w0.align_start_s, run.steps.back().dwell_end_s);
  const SampleRange ra = samples_inside(run.imu, t_first, w0.align_start_s, w0.rotate_start_s);
  if (ra.size() < 2)
    throw InputError(first + ": no IMU samples in its alignment window; record the run again");

  // Initial attitude: the first static window, coarse (the filter levels and
  // gyrocompasses itself from its diffuse attitude prior).
  const AlignmentResult al = align_static(std::span(run.imu).subspan(ra.begin, ra.size()),
                                          prev_t(ra.begin), comp, site, false);
  NavigatorConfig cfg;
  cfg.site = site;
  cfg.coning = opt.coning;
  cfg.sculling = opt.sculling;
  Navigator nav(cfg);
  nav.start(al.C_bn);

  // Covariance in blocks (rig/calib/kalman_covariance.h), parameters scaled by their
  // prior sigma.
  KalmanCovariance<N> P(opt);
  VecK xk = VecK::Zero();  // scaled dk estimate (stays 0 for terms left out)
  const auto S0 = prior_sigma.asDiagonal();
  const double R = opt.velocity_sigma_mps * opt.velocity_sigma_mps;
  const Vec3 w_ie_n = site.w_ie_n();

  KalmanPass out;
  StepLocator locate(run.steps);
  out.steps.resize(run.steps.size());
  for (size_t k = 0; k < run.steps.size(); ++k) out.steps[k].step = run.steps[k].step;
  double nis_sum = 0;
  // The last `window` NIS values (ring, one spare slot) and their sum.
  const int window = std::max(1, opt.nis_window);
  std::vector<double> window_nis(static_cast<size_t>(window) + 1, 0.0);
  double window_sum = 0;
  std::vector<double> window_nu2(window_nis.size(), 0.0);  // |innovation|^2 (m/s)^2
  double window_nu2_sum = 0;

  // The table rests in each step's alignment and dwell windows: blocks
  // there last static_block_s (f and w constant, so the block model is as
  // exact as in 0.1-s blocks, at a tenth of the covariance work) and end at
  // the window's edge. `rest_end` is the end of the window holding the
  // current block's first sample, or -inf in motion.
  std::vector<std::pair<double, double>> rest;
  for (const StepWindow& w : run.steps) {
    rest.emplace_back(w.align_start_s, w.rotate_start_s);
    rest.emplace_back(w.rotate_end_s, w.dwell_end_s);
  }
  size_t rest_k = 0;
  // The end of the rest window holding (t0, t1], or -inf.
  auto rest_window_end = [&](double t0, double t1) {
    while (rest_k < rest.size() && rest[rest_k].second < t1) ++rest_k;
    return rest_k < rest.size() && rest[rest_k].first <= t0 ? rest[rest_k].second : -INFINITY;
  };
  double rest_end = -INFINITY;
  bool block_open = false;

  Vec3 blk_th = Vec3::Zero(), blk_dv = Vec3::Zero();
  double blk_dt = 0;
  Mat3 C_start = nav.C_bn();
  // Rate of the last sample interval of the previous block (for wdot).
  Vec3 w_last_prev = Vec3::Zero();
  bool have_w_last = false;
  for (size_t i = all.begin; i < all.end; ++i) {
    const ImuSample& s = run.imu[i];
    const double dt = s.t_s - prev_t(i);
    const Vec3 th = comp.dtheta(s.dtheta_b, dt), dv = comp.dv(s.dv_b, dt);
    nav.update(th, dv, dt);
    if (!block_open) {
      rest_end = rest_window_end(prev_t(i), s.t_s);
      block_open = true;
    }
    if (!have_w_last && dt > 0) {
      w_last_prev = th / dt;
      have_w_last = true;
    }
    blk_th += th;
    blk_dv += dv;
    blk_dt += dt;
    const bool at_rest = std::isfinite(rest_end);
    const double block_s = at_rest ? opt.static_block_s : opt.block_s;
    if (blk_dt < block_s - 0.5 * dt && i + 1 < all.end &&
        blk_th.squaredNorm() < opt.max_block_turn_rad * opt.max_block_turn_rad &&
        (!at_rest || run.imu[i + 1].t_s <= rest_end))
      continue;
    block_open = false;

    // Propagate over the block.
    const Mat3 C_end = nav.C_bn();
    const Mat3 C_mid = 0.5 * (C_start + C_end);
    const Vec3 w_b = blk_th / blk_dt, f_b = blk_dv / blk_dt;
    const Vec3 w_last = dt > 0 ? Vec3(th / dt) : w_last_prev;
    const Vec3 wdot_b = (w_last - w_last_prev) / blk_dt;
    const Vec3 fdot_b = -(w_b - C_mid.transpose() * w_ie_n).cross(f_b);
    w_last_prev = w_last;
    const KalmanBlockModel m =
        kalman_block_model(C_start, C_end, w_b, f_b, w_ie_n, blk_dt, wdot_b, fdot_b);
    const Mat6xK B = m.B.template leftCols<N>() * S0;
    P.propagate(m.A, B, C_mid, q, blk_dt);
    // Nav errors were reset to zero at the last update; what the current
    // dk estimate predicts since then:
    const Eigen::Matrix<double, 6, 1> x_nav = B * xk;

    // Zero-velocity update: z = v_computed = dv + noise.
    const Vec3 nu = nav.v_n() - x_nav.tail<3>();
    const Eigen::LLT<Mat3> llt(P.innovation_covariance(R));
    const Mat3 S_inv = llt.solve(Mat3::Identity());
    const double nis = nu.dot(S_inv * nu);
    const size_t step_k = locate.at(s.t_s);
    if (!std::isfinite(nis) || llt.info() != Eigen::Success) {
      // The innovation test fired earlier in this pass: that is where it
      // went wrong (the samples are finite: read_run checks them).
      if (out.divergence) throw InputError(out.divergence->what);
      throw InputError(
          "steps.csv: step " + std::to_string(run.steps[step_k].step) +
          ": the Kalman filter diverged (non-finite innovation at t = " + std::to_string(s.t_s) +
          " s); the IMU moved on the table there, or the error model lacks a term "
          "(try --terms)");
    }
    nis_sum += nis;
    const size_t slot = static_cast<size_t>(out.updates) % window_nis.size();
    const size_t oldest = static_cast<size_t>(out.updates + 1) % window_nis.size();
    window_nis[slot] = nis;
    window_sum += nis - window_nis[oldest];
    window_nu2[slot] = nu.squaredNorm();
    window_nu2_sum += window_nu2[slot] - window_nu2[oldest];
    const double min_nu2 = opt.min_divergent_innovation_mps * opt.min_divergent_innovation_mps;
    if (opt.innovation_test && !out.divergence && out.updates + 1 >= window &&
        window_sum > 3.0 * window * opt.max_window_nis && window_nu2_sum > 3.0 * window * min_nu2) {
      const double ratio = std::sqrt(window_sum / (3.0 * window));
      out.divergence = KalmanDivergence{run.steps[step_k].step, s.t_s, ratio, ""};
      out.divergence->what = ("steps.csv: step " + std::to_string(run.steps[step_k].step) +
                              ": the Kalman filter diverged at t = " + std::to_string(s.t_s) +
                              " s: its innovations are " + std::to_string(ratio) +
                              " times their predicted size over " + std::to_string(window) +
                              " updates (limit " + std::to_string(std::sqrt(opt.max_window_nis)) +
                              "); the IMU moved on the table, the noise is far from white, or the "
                              "error model lacks a term (try --terms)");
    }
    out.steps[step_k].mean_nis += nis;
    out.steps[step_k].updates += 1;
    ++out.updates;
    // Gains: K_x = P_x,v S^-1 (6x3), K_k = P_k,v S^-1 (Nx3).
    Eigen::Matrix<double, 6, 3> Kx;
    Eigen::Matrix<double, N, 3> Kk;
    P.update(S_inv, R, Kx, Kk);
    const Eigen::Matrix<double, 6, 1> x_post = x_nav + Kx * nu;
    xk += Kk * nu;
    // Feedback of attitude and velocity.
    nav.correct(x_post.head<3>(), x_post.tail<3>());
    C_start = nav.C_bn();
    blk_th.setZero();
    blk_dv.setZero();
    blk_dt = 0;
  }
  for (KalmanStepNis& st : out.steps)
    if (st.updates > 0) st.mean_nis /= 3.0 * st.updates;
  out.mean_nis = out.updates ? nis_sum / (3.0 * out.updates) : 0.0;
  P.Pkk = (0.5 * (P.Pkk + P.Pkk.transpose())).eval();
  out.dk.template head<N>() = S0 * xk;
  out.P.template topLeftCorner<N, N>() = S0 * P.Pkk * S0;
  return out;
}
}  // namespace

KalmanPass kalman_pass(const Run& run, const Compensator& comp, const NoiseDensities& q,
                       const TermVec& prior_sigma, const KalmanPassOptions& opt) {
  // The fewest parameter states that hold every term with a prior: the
  // core (21), core+Ka2 (24, the first 24 terms), core+Ka2+lever+tGA (the
  // first 31), or all 40. The terms left
  // out of a smaller state have zero prior and zero columns of B in the
  // larger one, so they never couple: only the cost differs (the 24-state
  // pass is ~2.5x cheaper per block than the 40).
  const auto none_beyond = [&](int n) {
    return (prior_sigma.tail(kNumTerms - n).array() == 0.0).all();
  };
  if (none_beyond(kNumParams)) return kalman_pass_n<kNumParams>(run, comp, q, prior_sigma, opt);
  if (none_beyond(Ka2z + 1)) return kalman_pass_n<Ka2z + 1>(run, comp, q, prior_sigma, opt);
  if (none_beyond(tGA + 1)) return kalman_pass_n<tGA + 1>(run, comp, q, prior_sigma, opt);
  return kalman_pass_n<kNumTerms>(run, comp, q, prior_sigma, opt);
}

}  // namespace rig
