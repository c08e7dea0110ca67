// KalmanCovariance's two-stage form against the full filter it stands for.
#include "rig/calib/kalman_covariance.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

namespace rig {
namespace {

/// Largest |a - b| over the largest |b| (relative difference of matrices).
double relative_difference(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1e-300, b.cwiseAbs().maxCoeff());
}

template <int N>
void expect_two_stage_equals_full_filter(unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  auto random = [&](int r, int c, double s) {
    Eigen::MatrixXd m(r, c);
    for (int i = 0; i < r; ++i)
      for (int j = 0; j < c; ++j) m(i, j) = s * g(rng);
    return m;
  };
  KalmanPassOptions o;
  KalmanCovariance<N> two(o);
  // The full (6 + N)-state covariance, the same start.
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(6 + N, 6 + N);
  P.topLeftCorner(6, 6) = two.Pt;
  P.bottomRightCorner(N, N).setIdentity();
  NoiseDensities q;
  q.q_gyro << 1e-12, 2e-12, 3e-12;
  q.q_accel << 1e-9, 2e-9, 1.5e-9;
  const double R = o.velocity_sigma_mps * o.velocity_sigma_mps;
  const double d = 0.1;
  for (int blk = 0; blk < 300; ++blk) {
    // A near the identity, B of the size the filter sees (scaled terms).
    const Eigen::Matrix<double, 6, 6> A =
        Eigen::Matrix<double, 6, 6>::Identity() + Eigen::Matrix<double, 6, 6>(random(6, 6, 1e-3));
    const Eigen::Matrix<double, 6, N> B = random(6, N, 1e-4);
    const Mat3 C_mid = Eigen::AngleAxisd(0.01 * blk, Vec3(0.3, -0.5, 0.8).normalized()).matrix();
    Eigen::MatrixXd F = Eigen::MatrixXd::Identity(6 + N, 6 + N);
    F.topLeftCorner(6, 6) = A;
    F.topRightCorner(6, N) = B;
    P = F * P * F.transpose();
    P.block(0, 0, 3, 3) += d * C_mid * q.q_gyro.asDiagonal() * C_mid.transpose();
    P.block(3, 3, 3, 3) += d * C_mid * q.q_accel.asDiagonal() * C_mid.transpose();
    two.propagate(A, B, C_mid, q, d);

    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(3, 6 + N);
    H.block(0, 3, 3, 3).setIdentity();
    const Eigen::MatrixXd S = H * P * H.transpose() + R * Eigen::MatrixXd::Identity(3, 3);
    const Eigen::MatrixXd K = P * H.transpose() * S.inverse();
    P = (P - K * H * P).eval();

    const Mat3 S_two = two.innovation_covariance(R);
    ASSERT_LT(relative_difference(S_two, S), 1e-9) << "block " << blk;
    Eigen::Matrix<double, 6, 3> Kx;
    Eigen::Matrix<double, N, 3> Kk;
    two.update(S_two.inverse(), R, Kx, Kk);
    ASSERT_LT(relative_difference(Kx, K.topRows(6)), 1e-8) << "block " << blk;
    ASSERT_LT(relative_difference(Kk, K.bottomRows(N)), 1e-8) << "block " << blk;
  }
  EXPECT_LT(relative_difference(two.Pkk, P.bottomRightCorner(N, N)), 1e-8);
  EXPECT_LT(relative_difference(two.nav_parameter_covariance(), P.topRightCorner(6, N)), 1e-8);
  EXPECT_LT(relative_difference(two.nav_covariance(), P.topLeftCorner(6, 6)), 1e-8);
  // The parameters were observed: the covariance shrank from the unit prior.
  EXPECT_LT(two.Pkk.diagonal().minCoeff(), 0.5);
  EXPECT_EQ((two.Pkk - two.Pkk.transpose()).cwiseAbs().maxCoeff(), 0.0);
}

TEST(KalmanCovariance, TwoStageFormEqualsTheFullFilter) {
  expect_two_stage_equals_full_filter<kNumParams>(1);
  expect_two_stage_equals_full_filter<kNumTerms>(2);
}

}  // namespace
}  // namespace rig
