#include "rig/calib/run_quality.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "rig/calib/kalman_solver.h"
#include "rig/calib/step_observation.h"
#include "rig/calib/systematic_solver.h"
#include "rig/proto/imu_can.h"

namespace rig {

namespace {

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

/// A sensor time (s), to the ms.
std::string fmt_s(double t_s) {
  char b[40];
  std::snprintf(b, sizeof b, "%.3f", t_s);
  return b;
}

const char* const kChannelNames[6] = {"dtheta_x_rad", "dtheta_y_rad", "dtheta_z_rad",
                                      "dv_x_mps",     "dv_y_mps",     "dv_z_mps"};

double interval_s(const Run& run, size_t i) {
  return i == 0 ? 1.0 / run.info.imu_rate_hz : run.imu[i].t_s - run.imu[i - 1].t_s;
}

double channel(const ImuSample& s, int c) {
  return c < 3 ? s.dtheta_b[c] : s.dv_b[c - 3];
}

/// The largest-magnitude component of a 3-vector channel group (for messages).
int largest(const Vec3& v, int offset) {
  int k = 0;
  for (int i = 1; i < 3; ++i)
    if (!(std::abs(v[i]) <= std::abs(v[k]))) k = i;
  return offset + k;
}

/// Fastest turn of the table in table.csv: the sum of the axes' rates
/// between readings bounds the body's rate relative to the base.
double table_max_rate_radps(const Run& run) {
  double w = 0;
  for (size_t i = 1; i < run.table.size(); ++i) {
    const double dt = run.table[i].t_s - run.table[i - 1].t_s;
    if (dt > 0)
      w = std::max(w, (run.table[i].angle_rad - run.table[i - 1].angle_rad).lpNorm<1>() / dt);
  }
  return w;
}

/// Physical bounds on every sample.
void check_bounds(const Run& run, const OutlierOptions& opt, std::vector<ImuOutlier>& out) {
  const double g = run.info.site.gravity_mps2;
  const double w_max =
      2.0 * table_max_rate_radps(run) + run.info.site.earth_rate_radps + opt.rate_margin_radps;
  const double f_lo = opt.specific_force_low_g * g;
  const double f_hi = opt.specific_force_high_g * g + w_max * w_max * 1.0;
  for (size_t i = 0; i < run.imu.size(); ++i) {
    const ImuSample& s = run.imu[i];
    const double dt = interval_s(run, i);
    const double w = s.dtheta_b.norm() / dt, f = s.dv_b.norm() / dt;
    if (!(w <= w_max)) {
      const int c = largest(s.dtheta_b, 0);
      out.push_back({i, std::string(kChannelNames[c]) + " = " + fmt(channel(s, c)) + ": rate " +
                            fmt(w) + " rad/s is more than the table turns (at most " + fmt(w_max) +
                            " rad/s from table.csv)"});
    } else if (!(f >= f_lo && f <= f_hi)) {
      const int c = largest(s.dv_b, 3);
      out.push_back({i, std::string(kChannelNames[c]) + " = " + fmt(channel(s, c)) +
                            ": specific force " + fmt(f) + " m/s^2 is outside [" + fmt(f_lo) +
                            ", " + fmt(f_hi) + "] m/s^2, impossible on the table"});
    }
  }
}

/// Robust test of one static window's samples [r.begin, r.end).
void check_static_window(const Run& run, SampleRange r, const OutlierOptions& opt,
                         std::vector<ImuOutlier>& out) {
  const size_t n = r.size();
  if (n < 20) return;
  std::vector<double> x(n), sorted(n), dev(n);
  const double scale[2] = {run.info.site.earth_rate_radps, run.info.site.gravity_mps2};
  for (int c = 0; c < 6; ++c) {
    for (size_t k = 0; k < n; ++k) {
      const size_t i = r.begin + k;
      x[k] = channel(run.imu[i], c) / interval_s(run, i);
    }
    sorted = x;
    std::sort(sorted.begin(), sorted.end());
    const double median = sorted[n / 2];
    // The floor keeps a noise-free (emulated) window's rounding from counting.
    const double floor = 1e-9 * (std::abs(median) + scale[c / 3]);
    // Quantised data sit on a grid: never call one step of it an outlier.
    // Steps below the floor are the rounding of dv / dt, not the grid.
    double grid = INFINITY;
    for (size_t k = 1; k < n; ++k)
      if (sorted[k] - sorted[k - 1] > floor) grid = std::min(grid, sorted[k] - sorted[k - 1]);
    for (size_t k = 0; k < n; ++k) dev[k] = std::abs(x[k] - median);
    std::nth_element(dev.begin(), dev.begin() + n / 2, dev.end());
    const double mad = dev[n / 2];
    const double sigma = std::max({1.4826 * mad, std::isfinite(grid) ? grid : 0.0, floor});
    for (size_t k = 0; k < n; ++k) {
      if (!(std::abs(x[k] - median) > opt.robust_k * sigma)) continue;
      const size_t i = r.begin + k;
      out.push_back({i, std::string(kChannelNames[c]) + " = " + fmt(channel(run.imu[i], c)) +
                            " at rest: " + fmt(std::abs(x[k] - median) / sigma) +
                            " robust sigma from the window's median (at most " + fmt(opt.robust_k) +
                            ")"});
    }
  }
}

}  // namespace

std::vector<ImuOutlier> find_imu_outliers(const Run& run, const OutlierOptions& opt) {
  std::vector<ImuOutlier> out;
  if (run.imu.empty()) return out;
  check_bounds(run, opt, out);
  std::vector<std::pair<size_t, size_t>> done;  // a dwell is often the next step's alignment
  const double t_first = first_prev_t(run);
  for (const StepWindow& w : run.steps)
    for (const auto& [a, b] :
         {std::pair{w.align_start_s, w.rotate_start_s}, std::pair{w.rotate_end_s, w.dwell_end_s}}) {
      const SampleRange r = samples_inside(run.imu, t_first, a, b);
      if (std::find(done.begin(), done.end(), std::pair{r.begin, r.end}) != done.end()) continue;
      done.emplace_back(r.begin, r.end);
      check_static_window(run, r, opt, out);
    }
  // One entry per sample: the first reason found (bounds before the robust test).
  std::stable_sort(out.begin(), out.end(),
                   [](const ImuOutlier& a, const ImuOutlier& b) { return a.index < b.index; });
  out.erase(
      std::unique(out.begin(), out.end(),
                  [](const ImuOutlier& a, const ImuOutlier& b) { return a.index == b.index; }),
      out.end());
  return out;
}

std::string describe_outlier(const Run& run, const ImuOutlier& o) {
  return "imu.csv:" + std::to_string(run.imu_line(o.index)) + ": " + o.what;
}

std::vector<std::string> describe_outliers(const Run& run,
                                           const std::vector<ImuOutlier>& outliers) {
  std::vector<std::string> out;
  for (size_t i = 0; i < outliers.size() && i < kOutliersListed; ++i)
    out.push_back(describe_outlier(run, outliers[i]));
  return out;
}

std::vector<std::string> find_unfit_imu_samples(const Run& run) {
  std::vector<std::string> out;
  for (const ImuStatusRun& f : run.imu_status) {
    const unsigned unfit = f.status & proto::imu::kStatusUnfit;
    if (unfit == 0) continue;
    // The steps it reaches into. The sample at t_s covers (t_s - period,
    // t_s]: a step is the interval (align_start_s, dwell_end_s].
    const StepWindow* first = nullptr;
    const StepWindow* last = nullptr;
    for (const StepWindow& w : run.steps)
      if (f.end_s > w.align_start_s && f.start_s <= w.dwell_end_s) {
        if (!first) first = &w;
        last = &w;
      }
    if (!first) continue;
    std::string d =
        f.line ? run.imu_status_from + ":" + std::to_string(f.line) : run.imu_status_from;
    d += ": the IMU flagged " + std::to_string(f.samples) + " sample(s) ";
    d += proto::imu::status_text(unfit);
    d += " at ";
    d += fmt_s(f.start_s);
    if (f.samples > 1) {
      d += '-';  // (a string literal + std::string here trips GCC 12's -Wrestrict)
      d += fmt_s(f.end_s);
    }
    d += first == last
             ? " s, in step " + std::to_string(first->step)
             : " s, in steps " + std::to_string(first->step) + "-" + std::to_string(last->step);
    d += " (";
    d += fmt_s(first->align_start_s);
    d += '-';
    d += fmt_s(last->dwell_end_s);
    d += " s): data the IMU itself marks unfit";
    out.push_back(std::move(d));
  }
  return out;
}

void replace_imu_outliers(Run& run, const std::vector<ImuOutlier>& outliers) {
  std::vector<bool> bad(run.imu.size(), false);
  for (const auto& o : outliers) bad[o.index] = true;
  for (const auto& o : outliers) {
    const size_t i = o.index;
    size_t before = i, after = i + 1;
    while (before > 0 && bad[before - 1]) --before;
    while (after < run.imu.size() && bad[after]) ++after;
    // Good neighbours: before - 1 and after, where they exist.
    Vec3 w = Vec3::Zero(), f = Vec3::Zero();
    int n = 0;
    for (size_t j : {before - 1, after}) {
      if (j >= run.imu.size()) continue;  // before - 1 wrapped below 0, or after the end
      const double dt = interval_s(run, j);
      w += run.imu[j].dtheta_b / dt;
      f += run.imu[j].dv_b / dt;
      ++n;
    }
    if (n == 0) continue;
    const double dt = interval_s(run, i);
    run.imu[i].dtheta_b = w / n * dt;
    run.imu[i].dv_b = f / n * dt;
  }
}

std::vector<std::string> solve_problems(const SystematicResult& r) {
  std::vector<std::string> p;
  if (!r.converged)
    p.push_back("not converged after " + std::to_string(r.iterations) +
                " iteration(s) (last update " +
                fmt(r.update_over_sigma.empty() ? 0.0 : r.update_over_sigma.back()) + " sigma)");
  // A noise-free (emulated) run fits to rounding; its factor compares that
  // rounding with a noise model of zero and means nothing.
  const bool exact_fit = r.residual_sigma_mps2 <= kExactFitResidual_mps2;
  if (!(r.noise_model_factor <= kMaxNoiseModelFactor) && !exact_fit)
    p.push_back("noise-model factor " + fmt(r.noise_model_factor) + " above " +
                fmt(kMaxNoiseModelFactor) +
                ": the Y2 residuals are far larger than the sensor noise explains");
  return p;
}

std::vector<std::string> solve_problems(const KalmanResult& r) {
  std::vector<std::string> p;
  if (!r.converged)
    p.push_back("the Kalman filter's feedback iterations did not converge in " +
                std::to_string(r.iterations) + " passes (last update " +
                fmt(r.update_over_sigma.empty() ? 0.0 : r.update_over_sigma.back()) + " sigma)");
  return p;
}

}  // namespace rig
