// Linear sensitivity of the sensor errors to the 21 parameters: for a true
// rate w_b (rad/s) and specific force f_b (m/s^2), the rate error
//   dw_b = dMg w_b + Bg   and the specific-force error   df_b = dMa f_b + Ba
// are J * k with J the 6x21 matrix below (rows 0-2 dw_b, rows 3-5 df_b).
#pragma once

#include "rig/base/imu_errors.h"

namespace rig {

using Mat6x21 = Eigen::Matrix<double, 6, kNumParams>;
using Mat3x21 = Eigen::Matrix<double, 3, kNumParams>;

inline Mat6x21 error_jacobian(const Vec3& w_b, const Vec3& f_b) {
  Mat6x21 J = Mat6x21::Zero();
  // Gyro rows: (dMg w)_x = dKgx wx + Mgxy wy + Mgxz wz, and so on.
  J(0, dKgx) = w_b.x();
  J(0, Mgxy) = w_b.y();
  J(0, Mgxz) = w_b.z();
  J(1, Mgyx) = w_b.x();
  J(1, dKgy) = w_b.y();
  J(1, Mgyz) = w_b.z();
  J(2, Mgzx) = w_b.x();
  J(2, Mgzy) = w_b.y();
  J(2, dKgz) = w_b.z();
  J(0, Bgx) = 1;
  J(1, Bgy) = 1;
  J(2, Bgz) = 1;
  // Accelerometer rows: dMa lower triangular.
  J(3, dKax) = f_b.x();
  J(4, Mayx) = f_b.x();
  J(4, dKay) = f_b.y();
  J(5, Mazx) = f_b.x();
  J(5, Mazy) = f_b.y();
  J(5, dKaz) = f_b.z();
  J(3, Bax) = 1;
  J(4, Bay) = 1;
  J(5, Baz) = 1;
  return J;
}

}  // namespace rig
