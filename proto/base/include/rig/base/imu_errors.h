// The 21-parameter IMU error model of rig-run/1 (spec "IMU error model"):
//   dtheta_measured = (I + dMg) * dtheta + Bg * dt
//   dv_measured     = (I + dMa) * dv     + Ba * dt
// with dMa lower triangular (body frame defined by the accelerometers) and
// dMg full. Parameters are kept in one vector in the spec's order.
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string_view>

#include "rig/base/rotation.h"
#include "rig/base/units.h"

namespace rig {

inline constexpr int kNumParams = 21;
using ParamVec = Eigen::Matrix<double, kNumParams, 1>;
using ParamMat = Eigen::Matrix<double, kNumParams, kNumParams>;

/// Index of each parameter in ParamVec, in the spec's order.
enum Param : int {
  dKax,
  dKay,
  dKaz,
  Mayx,
  Mazx,
  Mazy,
  Bax,
  Bay,
  Baz,
  dKgx,
  dKgy,
  dKgz,
  Mgxy,
  Mgxz,
  Mgyx,
  Mgyz,
  Mgzx,
  Mgzy,
  Bgx,
  Bgy,
  Bgz
};

/// Names exactly as in rig-run/1 files.
inline constexpr std::array<std::string_view, kNumParams> kParamNames = {
    "dKax", "dKay", "dKaz", "Mayx", "Mazx", "Mazy", "Bax",  "Bay", "Baz", "dKgx", "dKgy",
    "dKgz", "Mgxy", "Mgxz", "Mgyx", "Mgyz", "Mgzx", "Mgzy", "Bgx", "Bgy", "Bgz"};

/// What a parameter is, for choosing the engineering unit people read.
enum class ParamKind { scale_factor, misalignment, accel_bias, gyro_bias };

inline constexpr ParamKind param_kind(int i) {
  if (i <= dKaz || (i >= dKgx && i <= dKgz)) return ParamKind::scale_factor;
  if (i <= Mazy || (i >= Mgxy && i <= Mgzy)) return ParamKind::misalignment;
  if (i <= Baz) return ParamKind::accel_bias;
  return ParamKind::gyro_bias;
}
/// Engineering unit name for people: ppm, arcsec, ug or deg/h.
inline constexpr std::string_view param_unit_name(int i) {
  switch (param_kind(i)) {
    case ParamKind::scale_factor:
      return "ppm";
    case ParamKind::misalignment:
      return "arcsec";
    case ParamKind::accel_bias:
      return "ug";
    case ParamKind::gyro_bias:
      return "deg/h";
  }
  return "";
}
/// SI value of one engineering unit of parameter i (divide SI by this to print).
inline constexpr double param_unit_si(int i) {
  switch (param_kind(i)) {
    case ParamKind::scale_factor:
      return kPpm;
    case ParamKind::misalignment:
      return kArcsec;
    case ParamKind::accel_bias:
      return kMicroG;
    case ParamKind::gyro_bias:
      return kDegPerHour;
  }
  return 1.0;
}

/// Index of a parameter by its spec name, or nullopt.
std::optional<int> param_index(std::string_view name);

/// The 21 errors, SI: scale factors and misalignments (-, rad), Ba (m/s^2),
/// Bg (rad/s).
struct ImuErrors {
  ParamVec k = ParamVec::Zero();

  Mat3 dMa() const {
    Mat3 M;
    M << k[dKax], 0, 0, k[Mayx], k[dKay], 0, k[Mazx], k[Mazy], k[dKaz];
    return M;
  }
  Mat3 dMg() const {
    Mat3 M;
    M << k[dKgx], k[Mgxy], k[Mgxz], k[Mgyx], k[dKgy], k[Mgyz], k[Mgzx], k[Mgzy], k[dKgz];
    return M;
  }
  Vec3 Ba() const { return k.segment<3>(Bax); }  ///< accelerometer bias, body (m/s^2)
  Vec3 Bg() const { return k.segment<3>(Bgx); }  ///< gyro bias, body (rad/s)
};

/// Applies the error model to true increments (no noise): what a sensor
/// with errors `e` outputs over an interval of dt_s seconds.
struct ErrorApplier {
  explicit ErrorApplier(const ImuErrors& e)
      : Mg(Mat3::Identity() + e.dMg()), Ma(Mat3::Identity() + e.dMa()), Bg(e.Bg()), Ba(e.Ba()) {}
  Mat3 Mg, Ma;
  Vec3 Bg, Ba;
  Vec3 dtheta(const Vec3& dtheta_true_b, double dt_s) const {
    return Mg * dtheta_true_b + Bg * dt_s;
  }
  Vec3 dv(const Vec3& dv_true_b, double dt_s) const { return Ma * dv_true_b + Ba * dt_s; }
};

/// Inverts the error model: error-free increments from measured ones, given
/// an estimate `e`. Precomputes the inverses so compensate() is cheap.
struct Compensator {
  Compensator() = default;
  explicit Compensator(const ImuErrors& e)
      : Mg_inv((Mat3::Identity() + e.dMg()).inverse()),
        Ma_inv((Mat3::Identity() + e.dMa()).inverse()),
        Bg(e.Bg()),
        Ba(e.Ba()) {}
  Mat3 Mg_inv = Mat3::Identity(), Ma_inv = Mat3::Identity();
  Vec3 Bg = Vec3::Zero(), Ba = Vec3::Zero();
  Vec3 dtheta(const Vec3& dtheta_meas_b, double dt_s) const {
    return Mg_inv * (dtheta_meas_b - Bg * dt_s);
  }
  Vec3 dv(const Vec3& dv_meas_b, double dt_s) const { return Ma_inv * (dv_meas_b - Ba * dt_s); }
};

}  // namespace rig
