#include "rig/calib/alignment.h"

#include <Eigen/SVD>
#include <cmath>
#include <string>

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
  Vec3 sum_th = Vec3::Zero(), sum_dv = Vec3::Zero();
  double t_prev = prev_t_s;
  for (const ImuSample& s : samples) {
    const double dt = s.t_s - t_prev;
    t_prev = s.t_s;
    sum_th += comp.dtheta(s.dtheta_b, dt);
    sum_dv += comp.dv(s.dv_b, dt);
  }
  r.samples = static_cast<int>(samples.size());
  r.duration_s = samples.empty() ? 0.0 : samples.back().t_s - prev_t_s;
  if (r.samples < 2 || r.duration_s <= 0) throw InputError("alignment window holds no IMU samples");
  r.f_b = sum_dv / r.duration_s;
  r.w_ib_b = sum_th / r.duration_s;
  r.C_bn = coarse_alignment(r.f_b, r.w_ib_b);
  if (!fine) return r;

  // Fine loop: levelling + gyrocompass on the window means, with the full
  // (not small-angle) attitude each pass: level until the computed mean
  // specific force has no horizontal part, then turn about Up until the
  // computed east rate vanishes. Its equilibrium is the analytic one (the
  // least-squares attitude of a static window), which alignment_error_maps
  // linearises, so the observation and noise models hold for it. A loop
  // that levels on the navigated velocity instead would weight the window's
  // noise differently (the slope at one end of the window is ~3x noisier
  // than its mean) and break that consistency.
  const double g = site.gravity_mps2;
  const Vec3 w_ie_n = site.w_ie_n();
  for (int pass = 0; pass < 2; ++pass) {
    const Vec3 f_c = r.C_bn * r.f_b;  // computed mean specific force, nav
    Vec3 phi;
    phi.x() = f_c.y() / g;
    phi.y() = -f_c.x() / g;
    const Vec3 w_c = r.C_bn * r.w_ib_b;  // computed Earth rate, nav
    phi.z() = (w_c.x() + phi.y() * w_c.z()) / w_ie_n.y();
    r.C_bn = (Mat3::Identity() + skew(phi)) * r.C_bn;
    Eigen::JacobiSVD<Mat3> svd(r.C_bn, Eigen::ComputeFullU | Eigen::ComputeFullV);
    r.C_bn = svd.matrixU() * svd.matrixV().transpose();
  }
  return r;
}

AlignmentErrorMaps alignment_error_maps(const AlignmentResult& a, const Site& site) {
  const double g = site.gravity_mps2;
  const Vec3 w = site.w_ie_n();
  const Mat3& C = a.C_bn;
  AlignmentErrorMaps m;
  m.M_w.setZero();
  m.M_f.setZero();
  // Computed f_n = f_n + C df_b + f_n x phi must have zero E and N:
  //   (C df)_E - g phi_N = 0,  (C df)_N + g phi_E = 0.
  m.M_f.row(0) = -C.row(1) / g;
  m.M_f.row(1) = C.row(0) / g;
  // Computed w_n = w + C dw_b + w x phi must have zero E:
  //   (C dw)_E + w_N phi_U - w_U phi_N = 0.
  m.M_f.row(2) = w.z() / w.y() * m.M_f.row(1);
  m.M_w.row(2) = -C.row(0) / w.y();
  return m;
}

Mat3x21 alignment_sensitivity(const AlignmentResult& a, const Site& site) {
  const Mat6x21 J = error_jacobian(a.w_ib_b, a.f_b);
  const AlignmentErrorMaps m = alignment_error_maps(a, site);
  return m.M_w * J.topRows<3>() + m.M_f * J.bottomRows<3>();
}

}  // namespace rig
