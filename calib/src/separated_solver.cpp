#include "rig/calib/separated_solver.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "rig/calib/error_jacobian.h"
#include "rig/calib/least_squares.h"
#include "rig/calib/step_observation.h"
#include "rig/calib/systematic_solver.h"

namespace rig {

Vec3 table_angles_at(const std::vector<TableSample>& table, double t) {
  if (t <= table.front().t_s) return table.front().angle_rad;
  if (t >= table.back().t_s) return table.back().angle_rad;
  auto it = std::upper_bound(table.begin(), table.end(), t,
                             [](double x, const TableSample& s) { return x < s.t_s; });
  const TableSample& b = *it;
  const TableSample& a = *(it - 1);
  const double u = (t - a.t_s) / (b.t_s - a.t_s);
  return a.angle_rad + u * (b.angle_rad - a.angle_rad);
}

namespace {

/// Unit vector, body frame, of turntable axis `axis` (0 outer, 1 middle,
/// 2 inner) at the given angles: w_nb_b = sum of axis_b * angle rate.
Vec3 axis_in_body(Geometry g, int axis, const Vec3& ang) {
  const double mid = ang[1], inn = ang[2];
  if (g == Geometry::horizontal) {
    switch (axis) {
      case 0:
        return (Rz(mid) * Ry(inn)).transpose() * Vec3::UnitX();
      case 1:
        return Ry(inn).transpose() * Vec3::UnitZ();
      default:
        return Vec3::UnitY();
    }
  }
  switch (axis) {
    case 0:
      return (Rx(mid) * Ry(inn)).transpose() * Vec3::UnitZ();
    case 1:
      return Ry(inn).transpose() * Vec3::UnitX();
    default:
      return Vec3::UnitY();
  }
}

Mat3 table_attitude(const RunInfo& info, const Vec3& ang) {
  return table_C_bn(info.geometry, info.base_azimuth_rad, ang[0], ang[1], ang[2]);
}

}  // namespace

SeparatedResult solve_separated(const Run& run) {
  const RunInfo& info = run.info;
  const double t_first = first_prev_t(run);
  auto prev_t = [&](size_t i) { return i == 0 ? t_first : run.imu[i - 1].t_s; };
  SeparatedResult res;

  // ---- accelerometers: distinct static windows.
  std::vector<std::pair<double, double>> windows;
  for (const StepWindow& w : run.steps) {
    for (auto win : {std::make_pair(w.align_start_s, w.rotate_start_s),
                     std::make_pair(w.rotate_end_s, w.dwell_end_s)}) {
      bool dup = false;
      for (auto& o : windows)
        if (std::abs(o.first - win.first) < 1e-6 && std::abs(o.second - win.second) < 1e-6)
          dup = true;
      if (!dup) windows.push_back(win);
    }
  }
  const Vec3 g_up(0, 0, info.site.gravity_mps2);
  Eigen::MatrixXd Aa(3 * windows.size(), 9);
  Eigen::VectorXd ba(3 * windows.size());
  int na = 0;
  for (auto [a, b] : windows) {
    const SampleRange r = samples_inside(run.imu, t_first, a, b);
    if (r.size() < 2) continue;
    Vec3 sum_dv = Vec3::Zero();
    for (size_t i = r.begin; i < r.end; ++i) sum_dv += run.imu[i].dv_b;
    const double T = run.imu[r.end - 1].t_s - prev_t(r.begin);
    const Vec3 ang = table_angles_at(run.table, 0.5 * (a + b));
    const Vec3 f_true_b = table_attitude(info, ang).transpose() * g_up;
    const Mat6x21 J = error_jacobian(Vec3::Zero(), f_true_b);
    Aa.block<3, 9>(3 * na, 0) = J.block<3, 9>(3, 0);
    ba.segment<3>(3 * na) = sum_dv / T - f_true_b;
    ++na;
  }
  Aa.conservativeResize(3 * na, 9);
  ba.conservativeResize(3 * na);
  res.static_windows = na;

  // ---- gyros: each step's rotation, padded into the static periods.
  Eigen::MatrixXd Ag(3 * run.steps.size(), 12);
  Eigen::VectorXd bg(3 * run.steps.size());
  int ng = 0;
  for (const StepWindow& w : run.steps) {
    const double pad = std::min(
        {1.0, 0.5 * (w.rotate_start_s - w.align_start_s), 0.5 * (w.dwell_end_s - w.rotate_end_s)});
    const SampleRange r =
        samples_inside(run.imu, t_first, w.rotate_start_s - pad, w.rotate_end_s + pad);
    if (r.size() < 2) continue;
    const double ta = prev_t(r.begin), tb = run.imu[r.end - 1].t_s;
    Vec3 sum_th = Vec3::Zero();
    for (size_t i = r.begin; i < r.end; ++i) sum_th += run.imu[i].dtheta_b;
    const Vec3 ang_a = table_angles_at(run.table, ta), ang_b = table_angles_at(run.table, tb);
    const Vec3 d = ang_b - ang_a;
    int moving = -1, count = 0;
    for (int ax = 0; ax < 3; ++ax)
      if (std::abs(d[ax]) > 1e-6) {
        moving = ax;
        ++count;
      }
    if (count != 1)
      throw InputError("steps.csv: step " + std::to_string(w.step) + ": " + std::to_string(count) +
                       " turntable axes move during the rotation; the separated method needs "
                       "single-axis rotations (use --method systematic)");
    Vec3 theta_true = axis_in_body(info.geometry, moving, ang_a) * d[moving];
    // Earth rate over [ta, tb] along the reported attitude (trapezoid on
    // the table readings plus both ends).
    const Vec3 w_ie_n = info.site.w_ie_n();
    double t_prev = ta;
    Vec3 e_prev = table_attitude(info, ang_a).transpose() * w_ie_n;
    auto it = std::upper_bound(run.table.begin(), run.table.end(), ta,
                               [](double x, const TableSample& s) { return x < s.t_s; });
    for (;; ++it) {
      const bool end = it == run.table.end() || it->t_s >= tb;
      const double t = end ? tb : it->t_s;
      const Vec3 ang = end ? ang_b : it->angle_rad;
      const Vec3 e = table_attitude(info, ang).transpose() * w_ie_n;
      theta_true += 0.5 * (t - t_prev) * (e + e_prev);
      t_prev = t;
      e_prev = e;
      if (end) break;
    }
    const Mat6x21 J = error_jacobian(theta_true, Vec3::Zero());
    Ag.block<3, 9>(3 * ng, 0) = J.block<3, 9>(0, dKgx);
    Ag.block<3, 3>(3 * ng, 9) = (tb - ta) * Mat3::Identity();
    bg.segment<3>(3 * ng) = sum_th - theta_true;
    ++ng;
  }
  Ag.conservativeResize(3 * ng, 12);
  bg.conservativeResize(3 * ng);
  res.rotations = ng;

  const auto names = param_names();
  auto check = [&](const LeastSquaresResult& ls, int offset, int n, const char* what) {
    if (ls.rank < n) {
      std::vector<int> idx;
      for (int j : ls.unobservable) idx.push_back(j + offset);
      throw InputError(std::string("separated calibration: the run's ") + what + " leave " +
                       join_names(idx, names) +
                       " unobservable; the plan needs more distinct attitudes or rotation axes");
    }
  };
  const LeastSquaresResult la = solve_least_squares(Aa, ba);
  check(la, 0, 9, "static positions");
  const LeastSquaresResult lg = solve_least_squares(Ag, bg);
  check(lg, dKgx, 12, "rotations");
  res.estimate.k.head<9>() = la.x;
  res.estimate.k.tail<12>() = lg.x;
  res.sigma.head<9>() = (la.s * la.s * la.cov_unit.diagonal()).cwiseSqrt();
  res.sigma.tail<12>() = (lg.s * lg.s * lg.cov_unit.diagonal()).cwiseSqrt();
  res.accel_residual_mps2 = la.s;
  res.gyro_residual_rad = lg.s;
  return res;
}

}  // namespace rig
