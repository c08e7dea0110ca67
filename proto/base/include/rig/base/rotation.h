// Rotation helpers. Conventions (rig-run/1 spec):
//   n = local East-North-Up; rotations are active and right-handed;
//   C_bn takes body coordinates to nav: f_n = C_bn * f_b;
//   q_nb is the same rotation as a unit quaternion (Eigen's w,x,y,z).
// Small math lives here so it inlines on the real-time path.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace rig {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

/// Active rotation about x by angle a (rad).
inline Mat3 Rx(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 R;
  R << 1, 0, 0, 0, c, -s, 0, s, c;
  return R;
}
/// Active rotation about y by angle a (rad).
inline Mat3 Ry(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 R;
  R << c, 0, s, 0, 1, 0, -s, 0, c;
  return R;
}
/// Active rotation about z by angle a (rad).
inline Mat3 Rz(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 R;
  R << c, -s, 0, s, c, 0, 0, 0, 1;
  return R;
}

/// Skew-symmetric (cross-product) matrix: skew(a) * b == a.cross(b).
inline Mat3 skew(const Vec3& a) {
  Mat3 S;
  S << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return S;
}

/// Unit quaternion of a rotation vector phi (rad); exact, stable near zero.
inline Quat quat_from_rotvec(const Vec3& phi) {
  const double a2 = phi.squaredNorm();
  double half_sinc, c;
  if (a2 < 1e-12) {
    // Taylor series of sin(a/2)/a and cos(a/2) to well below double epsilon.
    half_sinc = 0.5 - a2 / 48.0 + a2 * a2 / 3840.0;
    c = 1.0 - a2 / 8.0 + a2 * a2 / 384.0;
  } else {
    const double a = std::sqrt(a2);
    half_sinc = std::sin(0.5 * a) / a;
    c = std::cos(0.5 * a);
  }
  return Quat(c, half_sinc * phi.x(), half_sinc * phi.y(), half_sinc * phi.z());
}

/// Rotation vector (rad) of a unit quaternion, angle in [0, pi].
inline Vec3 rotvec_from_quat(const Quat& q_in) {
  Quat q = q_in.w() < 0 ? Quat(-q_in.w(), -q_in.x(), -q_in.y(), -q_in.z()) : q_in;
  const Vec3 v = q.vec();
  const double s = v.norm();
  if (s < 1e-12) return 2.0 * v / q.w();
  return 2.0 * std::atan2(s, q.w()) / s * v;
}

/// Rotation vector (rad) of a rotation matrix.
inline Vec3 rotvec_from_dcm(const Mat3& C) {
  return rotvec_from_quat(Quat(C));
}

}  // namespace rig
