// Column-scaled least squares with rank and observability analysis, shared
// by the systematic and separated solvers.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace rig {

struct LeastSquaresResult {
  Eigen::VectorXd x;         ///< solution
  Eigen::MatrixXd cov_unit;  ///< (A^T A)^-1 (multiply by s^2)
  double s = 0;              ///< residual sigma: sqrt(RSS / (m - n)) (units of b)
  double rss = 0;            ///< residual sum of squares
  int rank = 0;
  double condition = 0;           ///< of the column-normalised A
  std::vector<int> unobservable;  ///< columns involved in the null space
};

/// Solves A x = b in the least-squares sense. Columns are normalised to unit
/// length first so the rank test and the condition number do not depend on
/// units. Rank uses a relative singular-value threshold.
LeastSquaresResult solve_least_squares(const Eigen::MatrixXd& A, const Eigen::VectorXd& b,
                                       double rank_tol = 1e-9);

/// "dKgz, Bgz" from column indices and names.
std::string join_names(const std::vector<int>& idx, const std::vector<std::string>& names);

}  // namespace rig
