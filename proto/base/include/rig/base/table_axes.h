// The turntable's three axes, indexed as in table.csv and table_C_bn, and
// the table's frames (rig-run/1 "Frames and conventions"): attitude and
// body rate from the gimbal angles.
#pragma once

#include "rig/base/rotation.h"

namespace rig {

// In rig::base so that these and the drivers' rig::drivers::Axis (an enum
// class) and kNumAxes do not meet where both namespaces are used.
namespace base {
inline constexpr int kNumAxes = 3;
/// Axis index: outer = 0, middle = 1, inner = 2 (the order of table.csv).
enum Axis : int { outer = 0, middle = 1, inner = 2 };
}  // namespace base

enum class Geometry { horizontal, vertical };

/// C_bn of a three-axis turntable (spec "Frames and conventions"); angles (rad).
inline Mat3 table_C_bn(Geometry g, double psi0, double outer, double middle, double inner) {
  return g == Geometry::horizontal ? Mat3(Rz(psi0) * Rx(outer) * Rz(middle) * Ry(inner))
                                   : Mat3(Rz(psi0) * Rz(outer) * Rx(middle) * Ry(inner));
}

/// Rate of body w.r.t. nav, in body (rad/s), from the gimbal angles (rad)
/// and their rates (rad/s), both ordered outer, middle, inner.
///   horizontal: (Rz(mid) Ry(inn))^T [w_out,0,0] + Ry(inn)^T [0,0,w_mid] + [0,w_inn,0]
///   vertical:   (Rx(mid) Ry(inn))^T [0,0,w_out] + Ry(inn)^T [w_mid,0,0] + [0,w_inn,0]
inline Vec3 w_nb_b(Geometry g, const Vec3& angle, const Vec3& rate) {
  const Mat3 Ry_inn = Ry(angle[2]);
  if (g == Geometry::horizontal) {
    const Mat3 M = Rz(angle[1]) * Ry_inn;
    return M.transpose() * Vec3(rate[0], 0, 0) + Ry_inn.transpose() * Vec3(0, 0, rate[1]) +
           Vec3(0, rate[2], 0);
  }
  const Mat3 M = Rx(angle[1]) * Ry_inn;
  return M.transpose() * Vec3(0, 0, rate[0]) + Ry_inn.transpose() * Vec3(rate[1], 0, 0) +
         Vec3(0, rate[2], 0);
}

}  // namespace rig
