#include "rig/calib/alignment.h"

#include <Eigen/SVD>
#include <cmath>
#include <string>

#include "rig/calib/dwell_fit.h"
#include "rig/calib/navigator.h"

namespace rig {

Mat3 coarse_alignment(const Vec3& f_b, const Vec3& w_ib_b) {
  const double fn = f_b.norm();
  if (!(fn > 0.5))
    throw InputError("alignment: mean specific force " + std::to_string(fn) +
                     " m/s^2 is not gravity; the IMU must be at rest in the alignment window");
  const Vec3 u_b = f_b / fn;
  Vec3 e_b = w_ib_b.cross(u_b);
  const double en = e_b.norm();
  if (!(en > 1e-3 * w_ib_b.norm()) || !(en > 0))
    throw InputError(
        "alignment: Earth rate is parallel to gravity (a pole?) or zero; "
        "gyrocompass alignment needs a horizontal Earth-rate component");
  e_b /= en;
  const Vec3 n_b = u_b.cross(e_b);
  Mat3 C_bn;
  C_bn.row(0) = e_b.transpose();
  C_bn.row(1) = n_b.transpose();
  C_bn.row(2) = u_b.transpose();
  return C_bn;
}

AlignmentResult align_static(std::span<const ImuSample> samples, double prev_t_s,
                             const Compensator& comp, const Site& site, bool fine) {
  AlignmentResult r;
  // Sum in blocks of ~1 s: static data, so block sums lose nothing and the
  // fine loop below runs on a few hundred points.
  struct Block {
    Vec3 dtheta, dv;
    double dt;
  };
  std::vector<Block> blocks;
  blocks.reserve(samples.size() / 50 + 2);
  Vec3 sum_th = Vec3::Zero(), sum_dv = Vec3::Zero();
  Block cur{Vec3::Zero(), Vec3::Zero(), 0.0};
  double t_prev = prev_t_s;
  for (const ImuSample& s : samples) {
    const double dt = s.t_s - t_prev;
    t_prev = s.t_s;
    const Vec3 th = comp.dtheta(s.dtheta_b, dt), dv = comp.dv(s.dv_b, dt);
    sum_th += th;
    sum_dv += dv;
    cur.dtheta += th;
    cur.dv += dv;
    cur.dt += dt;
    if (cur.dt >= 1.0) {
      blocks.push_back(cur);
      cur = Block{Vec3::Zero(), Vec3::Zero(), 0.0};
    }
  }
  if (cur.dt > 0) blocks.push_back(cur);
  r.samples = static_cast<int>(samples.size());
  r.duration_s = samples.empty() ? 0.0 : samples.back().t_s - prev_t_s;
  if (r.samples < 2 || r.duration_s <= 0) throw InputError("alignment window holds no IMU samples");
  r.f_b = sum_dv / r.duration_s;
  r.w_ib_b = sum_th / r.duration_s;
  r.C_bn = coarse_alignment(r.f_b, r.w_ib_b);
  if (!fine || blocks.size() < 4) return r;

  // Fine loop: navigate the window from the current attitude and level it
  // with the velocity slope at the window start (dv_E/dt = -g phi_N,
  // dv_N/dt = g phi_E); then gyrocompass: turn about Up until the computed
  // east rate vanishes. Its equilibrium is the analytic one above, which
  // alignment_sensitivity linearises; the loop removes what the coarse
  // solution's small-angle nonlinearity leaves.
  NavigatorConfig cfg;
  cfg.site = site;
  const double g = site.gravity_mps2;
  const Vec3 w_ie_n = site.w_ie_n();
  for (int pass = 0; pass < 2; ++pass) {
    Navigator nav(cfg);
    nav.start(r.C_bn);
    QuadraticFitter fit(r.duration_s);
    double t = 0;
    for (const Block& b : blocks) {
      nav.update(b.dtheta, b.dv, b.dt);
      t += b.dt;
      fit.add(t, nav.v_n());
    }
    const DwellFit f = fit.solve();
    Vec3 phi;
    phi.x() = f.axis[1].Y2 / g;
    phi.y() = -f.axis[0].Y2 / g;
    const Vec3 w_c = r.C_bn * r.w_ib_b;  // computed Earth rate, nav
    phi.z() = (w_c.x() + phi.y() * w_c.z()) / w_ie_n.y();
    r.C_bn = (Mat3::Identity() + skew(phi)) * r.C_bn;
    Eigen::JacobiSVD<Mat3> svd(r.C_bn, Eigen::ComputeFullU | Eigen::ComputeFullV);
    r.C_bn = svd.matrixU() * svd.matrixV().transpose();
  }
  return r;
}

Mat3x21 alignment_sensitivity(const AlignmentResult& a, const Site& site) {
  const Mat6x21 J = error_jacobian(a.w_ib_b, a.f_b);
  const Mat3x21 df_n = a.C_bn * J.bottomRows<3>();
  const Mat3x21 dw_n = a.C_bn * J.topRows<3>();
  const double g = site.gravity_mps2;
  const Vec3 w = site.w_ie_n();
  Mat3x21 dphi;
  // Computed f_n = f_n + C df_b + f_n x phi must have zero E and N:
  //   (C df)_E - g phi_N = 0,  (C df)_N + g phi_E = 0.
  dphi.row(1) = df_n.row(0) / g;
  dphi.row(0) = -df_n.row(1) / g;
  // Computed w_n = w + C dw_b + w x phi must have zero E:
  //   (C dw)_E + w_N phi_U - w_U phi_N = 0.
  dphi.row(2) = (w.z() * dphi.row(1) - dw_n.row(0)) / w.y();
  return dphi;
}

}  // namespace rig
