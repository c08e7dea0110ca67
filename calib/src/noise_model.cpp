#include "rig/calib/noise_model.h"

#include <algorithm>

namespace rig {

NoiseDensities estimate_noise_densities(const std::vector<StepObservation>& steps) {
  NoiseDensities q;
  double w = 0;
  for (const auto& s : steps) {
    if (s.scatter.n < 2 || s.scatter.dt_s <= 0) continue;
    const double n = s.scatter.n - 1;
    q.q_gyro += n * s.scatter.var_dtheta / s.scatter.dt_s;
    q.q_accel += n * s.scatter.var_dv / s.scatter.dt_s;
    w += n;
  }
  if (w > 0) {
    q.q_gyro /= w;
    q.q_accel /= w;
  }
  return q;
}

Eigen::MatrixXd y2_noise_covariance(const std::vector<StepObservation>& steps,
                                    const NoiseDensities& q) {
  const int n = static_cast<int>(steps.size());
  Eigen::MatrixXd R = Eigen::MatrixXd::Zero(3 * n, 3 * n);
  Eigen::Matrix<double, 6, 1> qd;
  qd << q.q_gyro, q.q_accel;
  auto span = [](const StepObservation& s) {
    return std::make_pair(s.noise.front().t0_s, s.noise.back().t1_s);
  };
  for (int a = 0; a < n; ++a) {
    if (steps[a].noise.empty()) continue;
    for (int b = a; b < n; ++b) {
      if (steps[b].noise.empty()) continue;
      const auto [a0, a1] = span(steps[a]);
      const auto [b0, b1] = span(steps[b]);
      if (std::min(a1, b1) <= std::max(a0, b0)) continue;
      // Both piece lists are time-ordered apart from the alignment piece,
      // which comes first and ends where the blocks begin.
      const auto& pa = steps[a].noise;
      const auto& pb = steps[b].noise;
      Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
      size_t i = 0, j = 0;
      while (i < pa.size() && j < pb.size()) {
        const double lo = std::max(pa[i].t0_s, pb[j].t0_s);
        const double hi = std::min(pa[i].t1_s, pb[j].t1_s);
        if (hi > lo) c += (hi - lo) * pa[i].G * qd.asDiagonal() * pb[j].G.transpose();
        if (pa[i].t1_s < pb[j].t1_s)
          ++i;
        else
          ++j;
      }
      R.block<3, 3>(3 * a, 3 * b) = c;
      if (a != b) R.block<3, 3>(3 * b, 3 * a) = c.transpose();
    }
  }
  return R;
}

}  // namespace rig
