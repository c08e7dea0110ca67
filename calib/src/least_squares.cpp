#include "rig/calib/least_squares.h"

#include <Eigen/SVD>
#include <cmath>

namespace rig {

LeastSquaresResult solve_least_squares(const Eigen::MatrixXd& A, const Eigen::VectorXd& b,
                                       double rank_tol) {
  const int m = static_cast<int>(A.rows()), n = static_cast<int>(A.cols());
  LeastSquaresResult r;
  Eigen::VectorXd scale(n);
  for (int j = 0; j < n; ++j) {
    const double c = A.col(j).norm();
    scale[j] = c > 0 ? 1.0 / c : 0.0;
  }
  const Eigen::MatrixXd As = A * scale.asDiagonal();
  // Full V: with fewer rows than columns the null space needs all of it.
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(As, Eigen::ComputeThinU | Eigen::ComputeFullV);
  const Eigen::VectorXd& sv = svd.singularValues();  // min(m, n) values
  const int k = static_cast<int>(sv.size());
  const double smax = k ? sv[0] : 0.0;
  r.rank = 0;
  for (int i = 0; i < k; ++i)
    if (sv[i] > rank_tol * smax) ++r.rank;
  r.condition = (r.rank == n && sv[n - 1] > 0) ? smax / sv[n - 1] : INFINITY;
  const Eigen::MatrixXd& V = svd.matrixV();  // n x n
  // Columns that take part in the null space (or are all zero).
  for (int j = 0; j < n; ++j) {
    bool involved = scale[j] == 0.0;
    for (int i = r.rank; i < n && !involved; ++i)
      if (std::abs(V(j, i)) > 0.1) involved = true;
    if (involved) r.unobservable.push_back(j);
  }
  // Pseudo-inverse restricted to the observable subspace.
  Eigen::VectorXd inv_sv = Eigen::VectorXd::Zero(k);
  for (int i = 0; i < r.rank; ++i) inv_sv[i] = 1.0 / sv[i];
  const auto Vk = V.leftCols(k);
  const Eigen::VectorXd xs = Vk * inv_sv.asDiagonal() * (svd.matrixU().transpose() * b);
  r.x = scale.asDiagonal() * xs;
  const Eigen::MatrixXd covs = Vk * inv_sv.cwiseAbs2().asDiagonal() * Vk.transpose();
  r.cov_unit = scale.asDiagonal() * covs * scale.asDiagonal();
  r.rss = (b - A * r.x).squaredNorm();
  r.s = m > r.rank ? std::sqrt(r.rss / (m - r.rank)) : 0.0;
  return r;
}

std::string join_names(const std::vector<int>& idx, const std::vector<std::string>& names) {
  std::string s;
  for (int i : idx) {
    if (!s.empty()) s += ", ";
    s += names[i];
  }
  return s;
}

}  // namespace rig
