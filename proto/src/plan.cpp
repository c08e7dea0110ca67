// Calibration plans; see plan.h and sim/README.md "Plans".
#include "rig/proto/plan.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "rig/base/toml_section.h"

namespace rig {

namespace {
double wrap_2pi(double a) {
  a = std::fmod(a, 2.0 * kPi);
  if (a < 0) a += 2.0 * kPi;
  return a >= 2.0 * kPi ? 0.0 : a;
}
/// Pre-rotation specific force direction at (alpha, beta), outer at 0: C_nb [0,0,1].
Vec3 f_before_rotation(const MiddleInner& s) {
  return Vec3(-std::sin(s.beta_rad), 0.0, std::cos(s.beta_rad));
}
/// A static window key (s): (0, kMaxPlanWindowS].
std::optional<double> window(TomlSection& t, const std::string& key) {
  return t.number_in(key, 0.0, kMaxPlanWindowS, "s (a window of at most a day)", false);
}
/// A plan-wide rate or acceleration key, in deg/s (deg/s^2), as rad/s (rad/s^2).
std::optional<double> rate(TomlSection& t, const std::string& key, const std::string& unit) {
  auto v = t.number_in(key, kMinPlanRateRadps / kDeg, 1000.0, unit);
  if (v) *v *= kDeg;
  return v;
}
}  // namespace

std::array<Vec3, 4> tetrahedron_vertices() {
  const double k = std::sqrt(3.0) / 3.0;
  return {Vec3(k, k, k), Vec3(-k, -k, k), Vec3(-k, k, -k), Vec3(k, -k, -k)};
}

std::array<MiddleInner, 2> solve_eq13(const Vec3& m) {
  // -sin a = m.y; cos a = +-sqrt(1 - m.y^2); then b from cos b cos a = m.x,
  // sin b cos a = m.z.
  const double a0 = std::asin(std::clamp(-m.y(), -1.0, 1.0));  // cos a0 >= 0
  std::array<MiddleInner, 2> out;
  for (int i = 0; i < 2; ++i) {
    const double a = i == 0 ? a0 : kPi - a0;
    const double ca = std::cos(a);
    out[i] = MiddleInner{wrap_2pi(a), wrap_2pi(std::atan2(m.z() / ca, m.x() / ca))};
  }
  return out;
}

std::array<MiddleInner, 4> equal_interval_angles() {
  const auto verts = tetrahedron_vertices();
  std::array<std::array<MiddleInner, 2>, 4> sol;
  for (int v = 0; v < 4; ++v) sol[v] = solve_eq13(verts[v]);
  // Try all 16 choices; keep the most uniform set of pre-rotation specific
  // forces: sum zero, then the largest minimum pairwise distance, then the
  // most cos a < 0 choices (the paper's Table 1).
  int best = -1;
  double best_min_dist = -1.0;
  int best_neg = -1;
  for (int c = 0; c < 16; ++c) {
    Vec3 f[4], sum = Vec3::Zero();
    int neg = 0;
    for (int v = 0; v < 4; ++v) {
      const int pick = (c >> v) & 1;
      neg += pick;
      f[v] = f_before_rotation(sol[v][pick]);
      sum += f[v];
    }
    if (sum.norm() > 1e-9) continue;
    double min_dist = 1e9;
    for (int i = 0; i < 4; ++i)
      for (int j = i + 1; j < 4; ++j) min_dist = std::min(min_dist, (f[i] - f[j]).norm());
    if (min_dist < 1e-9) continue;  // two positions see the same specific force
    const bool better = min_dist > best_min_dist + 1e-12 ||
                        (std::fabs(min_dist - best_min_dist) <= 1e-12 && neg > best_neg);
    if (better) {
      best = c;
      best_min_dist = min_dist;
      best_neg = neg;
    }
  }
  std::array<MiddleInner, 4> out;
  for (int v = 0; v < 4; ++v) out[v] = sol[v][(best >> v) & 1];
  return out;
}

Plan equal_interval_plan() {
  Plan plan;
  plan.name = "equal-interval";
  for (const MiddleInner& s : equal_interval_angles()) {
    PlanPosition p;
    p.angle_rad = {0.0, s.alpha_rad, s.beta_rad};
    p.rotations.assign(4, PlanRotation{base::Axis::outer, 0.5 * kPi, 0.0, 0.0, std::nullopt});
    plan.positions.push_back(p);
  }
  return plan;
}

Plan parse_plan_text(const std::string& text, const std::string& file) {
  const toml::table root = parse_toml(text, file);
  TomlSection top(root, file, "");
  Plan plan;
  plan.name = top.string("name").value_or("user plan");
  PlanDefaults& d = plan.defaults;
  d.align_s = window(top, "align_s");
  d.dwell_s = window(top, "dwell_s");
  d.settle_s = top.number_in("settle_s", 0.0, kMaxPlanWindowS, "s");
  d.rate_radps = rate(top, "rate_dps", "deg/s");
  d.accel_radps2 = rate(top, "accel_dps2", "deg/s^2");
  const toml::array* positions = top.array("position");
  top.finish();
  if (!positions || positions->empty())
    throw InputError(file +
                     ": no [[position]] tables; a plan needs at least one position with "
                     "its [[position.rotation]] entries");
  static const char* const kAxisNames[base::kNumAxes] = {"outer", "middle", "inner"};
  int index = 0;
  for (const toml::node& pn : *positions) {
    const std::string pp = "position[" + std::to_string(++index) + "]";
    if (!pn.is_table()) throw InputError(file + ": " + pp + " must be a table; write [[position]]");
    TomlSection ps(*pn.as_table(), file, pp);
    PlanPosition pos;
    for (int a = 0; a < base::kNumAxes; ++a)
      if (auto v = ps.number(std::string(kAxisNames[a]) + "_deg")) pos.angle_rad[a] = *v * kDeg;
    pos.align_s = window(ps, "align_s");
    pos.static_s = window(ps, "static_s").value_or(0.0);
    const toml::array* rots = ps.array("rotation");
    if (pos.align_s && (!rots || rots->empty()))
      ps.fail("align_s",
              "is given but the position has no rotations to align for; remove it or add "
              "[[position.rotation]] entries");
    ps.finish();
    if (rots) {
      int ri = 0;
      for (const toml::node& rn : *rots) {
        const std::string rp = pp + ".rotation[" + std::to_string(++ri) + "]";
        if (!rn.is_table())
          throw InputError(file + ": " + rp + " must be a table; write [[position.rotation]]");
        TomlSection rs(*rn.as_table(), file, rp);
        PlanRotation r;
        const std::string axis = rs.string("axis").value_or("outer");
        r.axis = -1;
        for (int a = 0; a < base::kNumAxes; ++a)
          if (axis == kAxisNames[a]) r.axis = a;
        if (r.axis < 0)
          rs.fail("axis", "= \"" + axis + "\" is unknown; use outer, middle or inner");
        auto angle = rs.number("angle_deg");
        if (!angle)
          throw InputError(file + ": " + rp + ".angle_deg is missing; give the signed turn in deg");
        if (*angle == 0.0) rs.fail("angle_deg", "is 0; a rotation must turn the axis");
        r.angle_rad = *angle * kDeg;
        if (auto v = rs.non_negative("rate_dps", true)) r.rate_radps = *v * kDeg;
        if (auto v = rs.non_negative("accel_dps2", true)) r.accel_radps2 = *v * kDeg;
        r.dwell_s = window(rs, "dwell_s");
        double repeat = rs.number("repeat").value_or(1.0);
        if (repeat < 1 || repeat != std::floor(repeat) || repeat > 1000)
          rs.fail("repeat", "= " + TomlSection::fmt(repeat) + " must be a whole number 1..1000");
        rs.finish();
        for (int k = 0; k < static_cast<int>(repeat); ++k) pos.rotations.push_back(r);
      }
    }
    plan.positions.push_back(pos);
  }
  if (plan.step_count() == 0)
    throw InputError(file + ": the plan has no rotations; add [[position.rotation]] entries");
  return plan;
}

TimedPlan timed_plan(const Plan& plan, const PlanTiming& defaults) {
  const PlanDefaults& d = plan.defaults;
  TimedPlan out;
  out.name = plan.name;
  out.timing.align_s = d.align_s.value_or(defaults.align_s);
  out.timing.dwell_s = d.dwell_s.value_or(defaults.dwell_s);
  out.timing.rate_radps = d.rate_radps.value_or(defaults.rate_radps);
  out.timing.accel_radps2 = d.accel_radps2.value_or(defaults.accel_radps2);
  out.timing.settle_s = d.settle_s.value_or(defaults.settle_s);
  const PlanTiming& t = out.timing;
  for (const PlanPosition& p : plan.positions) {
    TimedPosition& tp = out.positions.emplace_back();
    tp.angle_rad = p.angle_rad;
    tp.static_s = p.static_s;
    tp.align_s = p.align_s.value_or(t.align_s);
    for (const PlanRotation& r : p.rotations)
      tp.rotations.push_back(TimedRotation{
          r.axis, r.angle_rad, r.rate_radps > 0 ? r.rate_radps : t.rate_radps,
          r.accel_radps2 > 0 ? r.accel_radps2 : t.accel_radps2, r.dwell_s.value_or(t.dwell_s)});
  }
  return out;
}

Plan read_plan_file(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw InputError(file.string() + ": cannot open the plan file; check the path");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_plan_text(ss.str(), file.string());
}

namespace {
std::string toml_number(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  std::string t(b);
  if (t.find_first_of(".eEn") == std::string::npos) t += ".0";
  return t;
}
std::string toml_string(const std::string& v) {
  std::string out = "\"";
  for (unsigned char c : v) {
    if (c == '"' || c == '\\') {
      out.push_back('\\');
      out.push_back(static_cast<char>(c));
    } else if (c < 0x20 || c == 0x7f) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", c);
      out += b;
    } else {
      out.push_back(static_cast<char>(c));
    }
  }
  return out + "\"";
}
}  // namespace

std::string plan_file_text(const Plan& plan, const std::string& comment) {
  static const char* const kAxisNames[base::kNumAxes] = {"outer", "middle", "inner"};
  std::string t;
  size_t a = 0;
  while (!comment.empty() && a <= comment.size()) {
    const size_t b = std::min(comment.find('\n', a), comment.size());
    t += "# " + comment.substr(a, b - a) + "\n";
    a = b + 1;
  }
  t += "name = " + toml_string(plan.name) + "\n";
  const PlanDefaults& d = plan.defaults;
  if (d.align_s) t += "align_s = " + toml_number(*d.align_s) + "\n";
  if (d.dwell_s) t += "dwell_s = " + toml_number(*d.dwell_s) + "\n";
  if (d.settle_s) t += "settle_s = " + toml_number(*d.settle_s) + "\n";
  if (d.rate_radps) t += "rate_dps = " + toml_number(*d.rate_radps / kDeg) + "\n";
  if (d.accel_radps2) t += "accel_dps2 = " + toml_number(*d.accel_radps2 / kDeg) + "\n";
  for (const PlanPosition& p : plan.positions) {
    t += "\n[[position]]\n";
    for (int x = 0; x < base::kNumAxes; ++x)
      if (p.angle_rad[x])
        t += std::string(kAxisNames[x]) + "_deg = " + toml_number(*p.angle_rad[x] / kDeg) + "\n";
    if (p.align_s && !p.rotations.empty()) t += "align_s = " + toml_number(*p.align_s) + "\n";
    if (p.static_s > 0) t += "static_s = " + toml_number(p.static_s) + "\n";
    for (const PlanRotation& r : p.rotations) {
      t += "  [[position.rotation]]\n";
      t += std::string("  axis = \"") + kAxisNames[r.axis] + "\"\n";
      t += "  angle_deg = " + toml_number(r.angle_rad / kDeg) + "\n";
      if (r.rate_radps > 0) t += "  rate_dps = " + toml_number(r.rate_radps / kDeg) + "\n";
      if (r.accel_radps2 > 0) t += "  accel_dps2 = " + toml_number(r.accel_radps2 / kDeg) + "\n";
      if (r.dwell_s) t += "  dwell_s = " + toml_number(*r.dwell_s) + "\n";
    }
  }
  return t;
}

}  // namespace rig
