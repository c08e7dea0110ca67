// The Kalman estimator's covariance in blocks (calib/README.md "Kalman
// estimator"): the nav part Pxx (attitude, velocity), the nav-parameter
// part Pxk and the parameter part Pkk, the parameters scaled by their prior
// sigma (unit prior). One piece for the filter's pass (kalman_filter.cpp)
// and the plan's predicted covariance (plan_covariance.cpp), which runs the
// same propagation and zero-velocity update along the nominal trajectory.
// Fixed sizes, no allocation.
#pragma once

#include <Eigen/Core>

#include "rig/calib/kalman_filter.h"

namespace rig {

template <int N>
struct KalmanCovariance {
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  using Mat6xK = Eigen::Matrix<double, 6, N>;
  using MatK = Eigen::Matrix<double, N, N>;

  Mat6 Pxx = Mat6::Zero();
  Mat6xK Pxk = Mat6xK::Zero();
  MatK Pkk = MatK::Identity();

  /// The initial attitude's level and heading sigma, the velocity's 1e-3
  /// of the observation sigma; no nav-parameter correlation; unit prior.
  explicit KalmanCovariance(const KalmanPassOptions& o) {
    Pxx.diagonal() << o.level_sigma_rad, o.level_sigma_rad, o.heading_sigma_rad,
        1e-3 * o.velocity_sigma_mps, 1e-3 * o.velocity_sigma_mps, 1e-3 * o.velocity_sigma_mps;
    Pxx = Pxx.cwiseAbs2().eval();
  }

  /// Over a block of d seconds: nav transition A, parameter input B (scaled
  /// by the prior sigma), white sensor noise q rotated by the mid-block C.
  void propagate(const Mat6& A, const Mat6xK& B, const Mat3& C_mid, const NoiseDensities& q,
                 double d) {
    const Mat6 U = A * Pxx + B * Pxk.transpose();
    Pxk = (A * Pxk + B * Pkk).eval();
    Pxx = U * A.transpose() + Pxk * B.transpose();
    Pxx.template topLeftCorner<3, 3>() += d * C_mid * q.q_gyro.asDiagonal() * C_mid.transpose();
    Pxx.template bottomRightCorner<3, 3>() +=
        d * C_mid * q.q_accel.asDiagonal() * C_mid.transpose();
    Pxx = (0.5 * (Pxx + Pxx.transpose())).eval();
  }

  /// The velocity innovation's covariance for observation variance R.
  Mat3 innovation_covariance(double R) const {
    Mat3 S = Pxx.template bottomRightCorner<3, 3>();
    S.diagonal().array() += R;
    return S;
  }

  /// The zero-velocity update with S^-1: sets the gains Kx (6x3) and Kk
  /// (Nx3) and shrinks the covariance.
  void update(const Mat3& S_inv, Eigen::Matrix<double, 6, 3>& Kx, Eigen::Matrix<double, N, 3>& Kk) {
    const Eigen::Matrix<double, 6, 3> Pxv = Pxx.template rightCols<3>();
    const Eigen::Matrix<double, N, 3> Pkv = Pxk.template bottomRows<3>().transpose();
    Kx = Pxv * S_inv;
    Kk = Pkv * S_inv;
    Pxx -= Kx * Pxv.transpose();
    Pxk -= Kx * Pkv.transpose();
    Pkk -= Kk * Pkv.transpose();
    Pxx = (0.5 * (Pxx + Pxx.transpose())).eval();
    Pkk = (0.5 * (Pkk + Pkk.transpose())).eval();
  }
};

}  // namespace rig
