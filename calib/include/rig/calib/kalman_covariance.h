// The Kalman estimator's covariance in blocks (calib/README.md "Kalman
// estimator"), the parameters scaled by their prior sigma (unit prior). One
// piece for the filter's pass (kalman_filter.cpp) and the plan's predicted
// covariance (plan_covariance.cpp), which runs the same propagation and
// zero-velocity update along the nominal trajectory. Fixed sizes, no
// allocation.
//
// Two-stage form (Friedland's separate-bias filter): the parameters are
// constant, so the full covariance of [nav error x; parameters k] is held
// as
//   Pkk          the parameters' covariance,
//   Pxk = V Pkk  V (6xN): the nav error's sensitivity to the parameters,
//   Pxx = Pt + V Pkk V^T, Pt (6x6): the covariance of a filter without
//                parameters (the "bias-free" filter).
// Propagation is then Pt <- A Pt A^T + Q and V <- A V + B, with no N x N
// product; the update shrinks Pkk by the same rank-3 term as the full
// filter and V, Pt by the bias-free gain. Algebraically equal to the full
// filter (KalmanCovariance.TwoStageFormEqualsTheFullFilter), about half its
// cost for 40 parameters.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/LU>

#include "rig/calib/kalman_filter.h"

namespace rig {

template <int N>
struct KalmanCovariance {
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  using Mat6xK = Eigen::Matrix<double, 6, N>;
  using MatK = Eigen::Matrix<double, N, N>;
  using MatKx3 = Eigen::Matrix<double, N, 3>;

  Mat6 Pt = Mat6::Zero();       ///< bias-free nav covariance (attitude, velocity)
  Mat6xK V = Mat6xK::Zero();    ///< d(nav error) / d(scaled parameters)
  MatK Pkk = MatK::Identity();  ///< the scaled parameters' covariance
  /// The parameters' covariance with the velocity error (N x 3), set by
  /// innovation_covariance() for the update that follows it.
  MatKx3 Pkv = MatKx3::Zero();

  /// The initial attitude's level and heading sigma, the velocity's 1e-3
  /// of the observation sigma; no nav-parameter correlation; unit prior.
  explicit KalmanCovariance(const KalmanPassOptions& o) {
    Pt.diagonal() << o.level_sigma_rad, o.level_sigma_rad, o.heading_sigma_rad,
        1e-3 * o.velocity_sigma_mps, 1e-3 * o.velocity_sigma_mps, 1e-3 * o.velocity_sigma_mps;
    Pt = Pt.cwiseAbs2().eval();
  }

  /// The full nav covariance Pxx = Pt + V Pkk V^T (for tests, not per block).
  Mat6 nav_covariance() const { return Pt + V * Pkk * V.transpose(); }
  /// The full nav-parameter covariance Pxk = V Pkk (for tests).
  Mat6xK nav_parameter_covariance() const { return V * Pkk; }

  /// Over a block of d seconds: nav transition A, parameter input B (scaled
  /// by the prior sigma), white sensor noise q rotated by the mid-block C.
  void propagate(const Mat6& A, const Mat6xK& B, const Mat3& C_mid, const NoiseDensities& q,
                 double d) {
    Pt = (A * Pt * A.transpose()).eval();
    Pt.template topLeftCorner<3, 3>() += d * C_mid * q.q_gyro.asDiagonal() * C_mid.transpose();
    Pt.template bottomRightCorner<3, 3>() += d * C_mid * q.q_accel.asDiagonal() * C_mid.transpose();
    Pt = (0.5 * (Pt + Pt.transpose())).eval();
    V = (A * V + B).eval();
  }

  /// The velocity innovation's covariance for observation variance R (the
  /// full filter's); sets Pkv for update().
  Mat3 innovation_covariance(double R) {
    const auto Vv = V.template bottomRows<3>();
    Pkv.noalias() = Pkk * Vv.transpose();
    Mat3 S = Pt.template bottomRightCorner<3, 3>() + Vv * Pkv;
    S = (0.5 * (S + S.transpose())).eval();
    S.diagonal().array() += R;
    return S;
  }

  /// The zero-velocity update with S^-1 of innovation_covariance(R) (same
  /// R): sets the full filter's gains Kx (6x3) and Kk (Nx3) and shrinks the
  /// covariance.
  void update(const Mat3& S_inv, double R, Eigen::Matrix<double, 6, 3>& Kx, MatKx3& Kk) {
    const Eigen::Matrix<double, 6, 3> Pxv = Pt.template rightCols<3>() + V * Pkv;
    Kx = Pxv * S_inv;
    Kk = Pkv * S_inv;
    // Pkk -= Pkv S^-1 Pkv^T as U U^T with S^-1 = L L^T (coefficient-wise:
    // for a rank-3 term ~1.6x faster than Eigen's blocked product).
    const Mat3 L = S_inv.llt().matrixL();
    const MatKx3 U = Pkv * L;
    Pkk.noalias() -= U.lazyProduct(U.transpose());
    Pkk = (0.5 * (Pkk + Pkk.transpose())).eval();
    // The bias-free filter's own update: gain Pt_xv (Pt_vv + R)^-1.
    Mat3 S_t = Pt.template bottomRightCorner<3, 3>();
    S_t.diagonal().array() += R;
    const Eigen::Matrix<double, 6, 3> K_t = Pt.template rightCols<3>() * S_t.inverse();
    const Eigen::Matrix<double, 3, N> Vv = V.template bottomRows<3>();
    V.noalias() -= K_t * Vv;
    const Eigen::Matrix<double, 3, 6> Pt_v = Pt.template bottomRows<3>();
    Pt.noalias() -= K_t * Pt_v;
    Pt = (0.5 * (Pt + Pt.transpose())).eval();
  }
};

}  // namespace rig
