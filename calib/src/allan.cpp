// Overlapping Allan deviation and IEEE 952 coefficients; see allan.h.
#include "rig/calib/allan.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>

#include "rig/base/units.h"

namespace rig::calib {

namespace {

constexpr double kLn2 = 0.69314718055994531;
constexpr double kMinAvarRelError = 0.1;  ///< fit weights: sigma^2 known to 10 % at best
constexpr double kVisibleShare = 0.25;    ///< a term this much of sigma^2 somewhere is visible
/// sigma^2(tau) per unit coefficient^2 of each term: Q, N, B, K.
std::array<double, 4> term_basis(double tau) {
  return {3.0 / (tau * tau), 1.0 / tau, 2.0 * kLn2 / kPi, tau / 3.0};
}

/// The samples of `run` whose interval (t_prev, t] lies inside `w`: [first, last).
std::pair<size_t, size_t> samples_inside(const Run& run, const StaticWindow& w) {
  const auto& imu = run.imu;
  const double period = 1.0 / run.info.imu_rate_hz;
  auto after = [](const ImuSample& s, double t) { return s.t_s < t; };
  // First sample whose interval starts at or after start: t_s - period >= start.
  size_t a =
      std::lower_bound(imu.begin(), imu.end(), w.start_s + period - 1e-9, after) - imu.begin();
  size_t b = std::upper_bound(imu.begin(), imu.end(), w.end_s + 1e-9,
                              [](double t, const ImuSample& s) { return t < s.t_s; }) -
             imu.begin();
  if (b < a) b = a;
  return {a, b};
}

}  // namespace

std::vector<StaticWindow> static_windows(const Run& run) {
  std::vector<StaticWindow> out;
  const StepWindow* prev = nullptr;
  for (const StepWindow& s : run.steps) {
    const bool align_is_prev_dwell = prev &&
                                     std::abs(s.align_start_s - prev->rotate_end_s) < 1e-6 &&
                                     std::abs(s.rotate_start_s - prev->dwell_end_s) < 1e-6;
    if (!align_is_prev_dwell) out.push_back({s.align_start_s, s.rotate_start_s});
    out.push_back({s.rotate_end_s, s.dwell_end_s});
    prev = &s;
  }
  out.insert(out.end(), run.static_windows.begin(), run.static_windows.end());
  std::stable_sort(out.begin(), out.end(), [](const StaticWindow& a, const StaticWindow& b) {
    return a.start_s < b.start_s;
  });
  return out;
}

double NoiseCoefficients::model_adev(double tau_s) const {
  const auto f = term_basis(tau_s);
  return std::sqrt(Q.value * Q.value * f[0] + N.value * N.value * f[1] + B.value * B.value * f[2] +
                   K.value * K.value * f[3]);
}

std::vector<AllanPoint> overlapping_adev(std::vector<std::vector<double>> windows, double dt_s) {
  // In place, each window becomes the cumulative sum (angle / velocity) of
  // its increments less their mean (a constant rate has no Allan variance;
  // this keeps the sums small), with a leading 0.
  size_t longest = 0;
  for (auto& c : windows) {
    if (c.empty()) continue;
    double mean = 0;
    for (double x : c) mean += x;
    mean /= static_cast<double>(c.size());
    double acc = 0;
    for (double& x : c) {
      acc += x - mean;
      x = acc;
    }
    c.insert(c.begin(), 0.0);
    longest = std::max(longest, c.size() - 1);
  }
  const auto& cum = windows;
  std::vector<size_t> ms;
  for (double m = 1; m <= static_cast<double>(longest) / 3.0; m *= std::cbrt(2.0)) {
    const auto mi = static_cast<size_t>(std::llround(m));
    if (ms.empty() || mi > ms.back()) ms.push_back(mi);
  }
  std::vector<AllanPoint> out;
  for (size_t m : ms) {
    double sum = 0, terms = 0, clusters = 0;
    for (const auto& c : cum) {
      const size_t n = c.empty() ? 0 : c.size() - 1;
      if (n < 2 * m + 1) continue;
      const double* x = c.data();
      double s = 0;
      for (size_t k = 0; k + 2 * m <= n; ++k) {
        const double d = x[k + 2 * m] - 2.0 * x[k + m] + x[k];
        s += d * d;
      }
      sum += s;
      terms += static_cast<double>(n - 2 * m + 1);
      clusters += std::floor(static_cast<double>(n) / static_cast<double>(m));
    }
    if (terms == 0 || clusters < 2) continue;
    const double tau = static_cast<double>(m) * dt_s;
    AllanPoint p;
    p.tau_s = tau;
    p.adev = std::sqrt(sum / (2.0 * tau * tau * terms));
    p.clusters = clusters;
    p.rel_error = 1.0 / std::sqrt(2.0 * (clusters - 1.0));
    out.push_back(p);
  }
  return out;
}

NoiseCoefficients fit_noise_coefficients(const std::vector<AllanPoint>& curve) {
  NoiseCoefficients c;
  std::vector<const AllanPoint*> pts;
  for (const auto& p : curve)
    if (p.adev > 0 && std::isfinite(p.adev)) pts.push_back(&p);
  if (pts.empty()) return c;
  // Rows weighted by the AVAR's own 1-sigma (2 rel_error of sigma^2), at
  // least 10 %: the many precise short-tau points would otherwise decide
  // the long-tau terms, and quantisation is seldom exactly white.
  const auto n = static_cast<Eigen::Index>(pts.size());
  Eigen::MatrixXd A(n, 4);
  Eigen::VectorXd y(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const AllanPoint& p = *pts[static_cast<size_t>(i)];
    const double avar = p.adev * p.adev;
    const double w = 1.0 / (avar * std::max(2.0 * p.rel_error, kMinAvarRelError));
    const auto f = term_basis(p.tau_s);
    for (int j = 0; j < 4; ++j) A(i, j) = f[j] * w;
    y(i) = avar * w;
  }
  // Non-negative least squares over 4 unknowns: the best of the 15 subsets
  // whose unconstrained solution is positive.
  Eigen::Vector4d best = Eigen::Vector4d::Zero();
  double best_r = y.squaredNorm();
  for (int mask = 1; mask < 16; ++mask) {
    std::vector<int> cols;
    for (int j = 0; j < 4; ++j)
      if (mask & (1 << j)) cols.push_back(j);
    if (static_cast<Eigen::Index>(cols.size()) > n) continue;
    Eigen::MatrixXd As(n, static_cast<Eigen::Index>(cols.size()));
    for (size_t k = 0; k < cols.size(); ++k) As.col(static_cast<Eigen::Index>(k)) = A.col(cols[k]);
    const Eigen::VectorXd x = As.colPivHouseholderQr().solve(y);
    if (!x.allFinite() || (x.array() <= 0).any()) continue;
    const double r = (As * x - y).squaredNorm();
    if (r < best_r) {
      best_r = r;
      best.setZero();
      for (size_t k = 0; k < cols.size(); ++k) best[cols[k]] = x[static_cast<Eigen::Index>(k)];
    }
  }
  auto model = [&](double tau) {
    const auto f = term_basis(tau);
    double m = 0;
    for (int i = 0; i < 4; ++i) m += best[i] * f[i];
    return m;
  };
  // The fit's scatter about the curve (RMS relative residual of sigma):
  // part of every interval, so that a curve the model does not follow
  // (quantisation limit cycles, a Gauss-Markov bump) widens them.
  double scatter = 0;
  for (const AllanPoint* p : pts) {
    const double r = std::sqrt(model(p->tau_s)) / p->adev - 1.0;
    scatter += r * r;
  }
  scatter = std::sqrt(scatter / static_cast<double>(pts.size()));
  NoiseCoefficient* out[4] = {&c.Q, &c.N, &c.B, &c.K};
  for (int j = 0; j < 4; ++j) {
    NoiseCoefficient& k = *out[j];
    k.value = std::sqrt(best[j]);
    // Read where the term is known best: the point of least relative
    // error over its share of sigma^2 (the coefficient, a square root, to
    // half the share's 2 rel_error / share), among the points where it is
    // at least a quarter of the model.
    double best_score = std::numeric_limits<double>::infinity();
    const AllanPoint* at = nullptr;
    for (const AllanPoint* p : pts) {
      const double m = model(p->tau_s);
      if (!(m > 0)) continue;
      const double share = best[j] * term_basis(p->tau_s)[j] / m;
      if (share < kVisibleShare) continue;
      const double score = p->rel_error / share;
      if (score < best_score) {
        best_score = score;
        at = p;
      }
    }
    k.visible = best[j] > 0 && at != nullptr;
    if (!k.visible) {
      k.low = 0;
      k.high = k.value;
      continue;
    }
    k.tau_s = at->tau_s;
    // Bias instability as IEEE 952 reads it: the curve's flat bottom over
    // sqrt(2 ln 2 / pi) = 0.664, at the point where the flat term shows best.
    if (j == 2) k.value = at->adev / std::sqrt(term_basis(1.0)[2]);
    const double r95 = 1.96 * std::sqrt(best_score * best_score + scatter * scatter);
    k.low = k.value / (1.0 + r95);
    k.high = k.value * (1.0 + r95);
  }
  return c;
}

AllanResult allan_analysis(const Run& run, double min_window_s) {
  AllanResult r;
  r.rate_hz = run.info.imu_rate_hz;
  const double dt = 1.0 / run.info.imu_rate_hz;
  std::vector<std::pair<size_t, size_t>> spans;
  for (const StaticWindow& w : static_windows(run)) {
    if (w.end_s - w.start_s < min_window_s) continue;
    const auto [a, b] = samples_inside(run, w);
    if (b - a < 8) continue;
    spans.emplace_back(a, b);
    const double len = static_cast<double>(b - a) * dt;
    r.longest_window_s = std::max(r.longest_window_s, len);
    r.total_static_s += len;
  }
  r.windows = static_cast<int>(spans.size());
  if (r.windows == 0)
    throw InputError(run.dir.string() + ": no static window (dwell, alignment or static.csv) of " +
                     std::to_string(static_cast<int>(min_window_s)) +
                     " s or more in steps.csv; record a run with longer dwells for the Allan "
                     "deviation");
  // One axis at a time: memory is one copy of one axis' static samples.
  for (int ax = 0; ax < 6; ++ax) {
    std::vector<std::vector<double>> inc;
    for (const auto& [a, b] : spans) {
      auto& v = inc.emplace_back();
      v.reserve(b - a + 1);  // + overlapping_adev's leading 0
      for (size_t i = a; i < b; ++i)
        v.push_back(ax < 3 ? run.imu[i].dtheta_b[ax] : run.imu[i].dv_b[ax - 3]);
    }
    AxisAllan& out = ax < 3 ? r.gyro[ax] : r.accel[ax - 3];
    out.curve = overlapping_adev(std::move(inc), dt);
    out.coef = fit_noise_coefficients(out.curve);
  }
  return r;
}

namespace {

/// IEEE units of each coefficient, gyro and accelerometer: scale (SI -> unit) and name.
struct UnitOf {
  double scale;
  const char* name;
};
constexpr double kSqrtHour = 60.0;  // sqrt(3600 s)
const UnitOf kGyroUnits[4] = {{1.0 / kArcsec, "arcsec"},
                              {kSqrtHour / kDeg, "deg/sqrt(h)"},
                              {1.0 / kDegPerHour, "deg/h"},
                              {kSqrtHour / kDegPerHour, "deg/h/sqrt(h)"}};
const UnitOf kAccelUnits[4] = {{1.0, "m/s"},
                               {kSqrtHour, "m/s/sqrt(h)"},
                               {1.0 / kMicroG, "ug"},
                               {kSqrtHour / kMicroG, "ug/sqrt(h)"}};
const char* const kTermNames[4] = {"Q", "N", "B", "K"};
const char* const kGyroTermTitles[4] = {"quantisation", "angle random walk", "bias instability",
                                        "rate random walk"};
const char* const kAccelTermTitles[4] = {"quantisation", "velocity random walk", "bias instability",
                                         "acceleration random walk"};
const char* const kAxes[3] = {"x", "y", "z"};

const NoiseCoefficient& term(const NoiseCoefficients& c, int j) {
  const NoiseCoefficient* t[4] = {&c.Q, &c.N, &c.B, &c.K};
  return *t[j];
}

}  // namespace

std::string allan_json(const AllanResult& r) {
  using nlohmann::json;
  json j = {{"format", "rig-allan/1"},
            {"rate_hz", r.rate_hz},
            {"windows", r.windows},
            {"longest_window_s", r.longest_window_s},
            {"total_static_s", r.total_static_s},
            {"confidence", 0.95}};
  for (int sensor = 0; sensor < 2; ++sensor) {
    const auto& axes = sensor == 0 ? r.gyro : r.accel;
    const UnitOf* units = sensor == 0 ? kGyroUnits : kAccelUnits;
    json s = json::object();
    for (int ax = 0; ax < 3; ++ax) {
      json curve = {
          {"tau_s", json::array()}, {"adev", json::array()}, {"rel_error", json::array()}};
      for (const auto& p : axes[ax].curve) {
        curve["tau_s"].push_back(p.tau_s);
        curve["adev"].push_back(p.adev);
        curve["rel_error"].push_back(p.rel_error);
      }
      json coef = json::object();
      for (int t = 0; t < 4; ++t) {
        const NoiseCoefficient& c = term(axes[ax].coef, t);
        coef[kTermNames[t]] = {{"si", c.value},
                               {"si_low", c.low},
                               {"si_high", c.high},
                               {"value", c.value * units[t].scale},
                               {"low", c.low * units[t].scale},
                               {"high", c.high * units[t].scale},
                               {"unit", units[t].name},
                               {"visible", c.visible},
                               {"tau_s", c.tau_s}};
      }
      s[kAxes[ax]] = {{"curve", curve}, {"coefficients", coef}};
    }
    j[sensor == 0 ? "gyro" : "accel"] = s;
  }
  j["units"] = {{"gyro_adev", "rad/s"}, {"accel_adev", "m/s^2"}};
  return j.dump(1) + "\n";
}

Figure allan_figure(const AllanResult& r, const std::string& title) {
  Figure fig;
  fig.title = title;
  fig.columns = 2;
  fig.width_px = 1200;
  fig.height_px = 520;
  for (int sensor = 0; sensor < 2; ++sensor) {
    const auto& axes = sensor == 0 ? r.gyro : r.accel;
    const double scale = sensor == 0 ? 1.0 / kDegPerHour : 1.0 / kMicroG;
    Panel p;
    p.title = sensor == 0 ? "gyro Allan deviation" : "accelerometer Allan deviation";
    p.xlabel = "tau (s)";
    p.ylabel = sensor == 0 ? "sigma (deg/h)" : "sigma (ug)";
    p.log_x = p.log_y = true;
    for (int ax = 0; ax < 3; ++ax) {
      Series s;
      s.title = kAxes[ax];
      for (const auto& pt : axes[ax].curve) {
        s.x.push_back(pt.tau_s);
        s.y.push_back(pt.adev * scale);
      }
      p.series.push_back(std::move(s));
    }
    // Slope lines of the x axis' visible terms over the curve's tau range.
    const auto& curve = axes[0].curve;
    if (!curve.empty()) {
      const double t0 = curve.front().tau_s, t1 = curve.back().tau_s;
      const char* slopes[4] = {"-1", "-1/2", "0", "+1/2"};
      for (int t = 0; t < 4; ++t) {
        const NoiseCoefficient& c = term(axes[0].coef, t);
        if (!c.visible) continue;
        Series line;
        line.style = SeriesStyle::dashed;
        line.title = std::string(kTermNames[t]) + " (x, slope " + slopes[t] + ")";
        for (int k = 0; k <= 16; ++k) {
          const double tau = t0 * std::pow(t1 / t0, k / 16.0);
          line.x.push_back(tau);
          line.y.push_back(c.value * std::sqrt(term_basis(tau)[t]) * scale);
        }
        p.series.push_back(std::move(line));
      }
    }
    fig.panels.push_back(std::move(p));
  }
  return fig;
}

std::string allan_table(const AllanResult& r) {
  std::string out;
  char line[256];
  std::snprintf(line, sizeof line,
                "Allan deviation: %d static windows, %.0f s in all, longest %.0f s, %.0f Hz "
                "(95 %% intervals)\n",
                r.windows, r.total_static_s, r.longest_window_s, r.rate_hz);
  out += line;
  for (int sensor = 0; sensor < 2; ++sensor) {
    const auto& axes = sensor == 0 ? r.gyro : r.accel;
    const UnitOf* units = sensor == 0 ? kGyroUnits : kAccelUnits;
    const char* const* titles = sensor == 0 ? kGyroTermTitles : kAccelTermTitles;
    for (int t = 0; t < 4; ++t) {
      std::snprintf(line, sizeof line, "  %-5s %s %-24s [%s]\n", sensor == 0 ? "gyro" : "accel",
                    kTermNames[t], titles[t], units[t].name);
      out += line;
      for (int ax = 0; ax < 3; ++ax) {
        const NoiseCoefficient& c = term(axes[ax].coef, t);
        if (c.visible)
          std::snprintf(line, sizeof line, "      %s  %.4g  (%.4g .. %.4g) at tau %.3g s\n",
                        kAxes[ax], c.value * units[t].scale, c.low * units[t].scale,
                        c.high * units[t].scale, c.tau_s);
        else
          std::snprintf(line, sizeof line, "      %s  not visible (fit %.3g)\n", kAxes[ax],
                        c.value * units[t].scale);
        out += line;
      }
    }
  }
  return out;
}

}  // namespace rig::calib
