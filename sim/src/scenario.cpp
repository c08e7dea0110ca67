// Scenarios: the built-in paper scenario and TOML scenario files; see
// scenario.h and sim/README.md "Scenario files".
#include "rig/sim/scenario.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "rig/base/toml_section.h"

namespace rig::sim {

Site Scenario::resolved_site() const {
  Site s = site;
  if (standard_earth) {
    s.gravity_mps2 = wgs84_normal_gravity(s.latitude_rad, s.height_m);
    s.earth_rate_radps = kEarthRateWgs84;
  }
  return s;
}

ExtendedErrors Scenario::true_errors() const {
  ExtendedErrors e(errors);
  e.k.tail<kNumTerms - kNumParams>() = extended.tail<kNumTerms - kNumParams>();
  return e;
}

ImuErrors paper_preset_errors() {
  ImuErrors e;
  auto& k = e.k;
  k[dKax] = 200 * kPpm, k[dKay] = 400 * kPpm, k[dKaz] = -300 * kPpm;
  k[Mayx] = 2 * kArcmin, k[Mazx] = 2 * kArcmin, k[Mazy] = 2 * kArcmin;
  k[Bax] = 600 * kMicroG, k[Bay] = 200 * kMicroG, k[Baz] = -300 * kMicroG;
  k[dKgx] = 600 * kPpm, k[dKgy] = -300 * kPpm, k[dKgz] = 100 * kPpm;
  k[Mgxy] = k[Mgxz] = k[Mgyx] = k[Mgyz] = k[Mgzx] = k[Mgzy] = 5 * kArcmin;
  k[Bgx] = -0.7 * kDegPerHour, k[Bgy] = 0.2 * kDegPerHour, k[Bgz] = 0.5 * kDegPerHour;
  return e;
}

std::string_view noise_convention_name(NoiseConvention c) {
  return c == NoiseConvention::per_sample ? "per_sample" : "one_second_average";
}

Scenario paper_scenario() {
  Scenario s;
  s.name = "paper";
  s.errors = paper_preset_errors();
  s.noise.accel_sigma_1s_mps2 = 10.0 * kMicroG;
  s.noise.gyro_sigma_1s_radps = 0.01 * kDegPerHour;
  s.plan = equal_interval_plan();
  return s;
}

namespace {

const char* const kAxisNames[kNumAxes] = {"outer", "middle", "inner"};

/// SI value of one unit named by a key suffix, for parameter kind `kind`.
std::optional<double> unit_si(ParamKind kind, const std::string& unit) {
  switch (kind) {
    case ParamKind::scale_factor:
      if (unit == "ppm") return kPpm;
      if (unit == "") return 1.0;
      break;
    case ParamKind::misalignment:
      if (unit == "arcsec") return kArcsec;
      if (unit == "arcmin") return kArcmin;
      if (unit == "rad") return 1.0;
      break;
    case ParamKind::accel_bias:
      if (unit == "ug") return kMicroG;
      if (unit == "mps2") return 1.0;
      break;
    case ParamKind::gyro_bias:
      if (unit == "dph") return kDegPerHour;
      if (unit == "radps") return 1.0;
      break;
  }
  return std::nullopt;
}
const char* unit_choices(ParamKind kind) {
  switch (kind) {
    case ParamKind::scale_factor:
      return "_ppm (or no suffix: dimensionless)";
    case ParamKind::misalignment:
      return "_arcsec, _arcmin or _rad";
    case ParamKind::accel_bias:
      return "_ug or _mps2";
    case ParamKind::gyro_bias:
      return "_dph or _radps";
  }
  return "";
}

/// SI value of one unit named by a key suffix for an extended term.
std::optional<double> extended_unit_si(TermGroup g, const std::string& unit) {
  switch (g) {
    case TermGroup::Ka2:
      if (unit == "ugpg2") return kMicroGPerG2;
      if (unit == "s2pm") return 1.0;
      break;
    case TermGroup::lever:
      if (unit == "mm") return 1e-3;
      if (unit == "cm") return 1e-2;
      if (unit == "m") return 1.0;
      break;
    case TermGroup::tGA:
      if (unit == "ms") return 1e-3;
      if (unit == "us") return 1e-6;
      if (unit == "s") return 1.0;
      break;
    case TermGroup::gsens:
      if (unit == "dphpg") return kDegPerHourPerG;
      if (unit == "radpspmps2") return 1.0;
      break;
    case TermGroup::core:
      break;
  }
  return std::nullopt;
}
const char* extended_unit_choices(TermGroup g) {
  switch (g) {
    case TermGroup::Ka2:
      return "_ugpg2 (ug/g^2) or _s2pm (s^2/m)";
    case TermGroup::lever:
      return "_mm, _cm or _m";
    case TermGroup::tGA:
      return "_ms, _us or _s";
    case TermGroup::gsens:
      return "_dphpg (deg/h/g) or _radpspmps2 ((rad/s)/(m/s^2))";
    case TermGroup::core:
      break;
  }
  return "";
}

void read_errors(const toml::table& t, const std::string& file, ImuErrors& e, TermVec& ext) {
  TomlSection sec(t, file, "imu.errors");
  if (auto preset = sec.string("preset")) {
    if (*preset == "paper")
      e = paper_preset_errors();
    else if (*preset == "zero")
      e = ImuErrors{};
    else
      sec.fail("preset", "= \"" + *preset + "\" is unknown; use \"paper\" or \"zero\"");
  }
  bool given[kNumTerms] = {};
  for (auto&& [k, v] : t) {
    const std::string key(k.str());
    if (key == "preset") continue;
    const size_t us = key.find('_');
    const std::string name = key.substr(0, us);
    const std::string unit = us == std::string::npos ? "" : key.substr(us + 1);
    const auto idx = term_index(name);
    if (!idx)
      sec.fail(key,
               "is not a known key; use preset or <parameter>_<unit> with a parameter "
               "name of rig-run/1 (dKax ... Bgz, Ka2x ... Ka2z, Lyx ... Lzz, tGA, Ggxx ... "
               "Ggzz), e.g. dKax_ppm = 200");
    if (*idx >= kNumParams) {
      const TermGroup g = term_group(*idx);
      const auto si = extended_unit_si(g, unit);
      if (!si)
        sec.fail(key, "has an unknown unit \"" + unit + "\"; for " + name + " use " +
                          extended_unit_choices(g));
      if (given[*idx]) sec.fail(key, "gives " + name + " a second time; keep one");
      given[*idx] = true;
      ext[*idx] = *sec.number(key) * *si;
      continue;
    }
    const ParamKind kind = param_kind(*idx);
    const auto si = unit_si(kind, unit);
    if (!si)
      sec.fail(key,
               "has an unknown unit \"" + unit + "\"; for " + name + " use " + unit_choices(kind));
    if (given[*idx]) sec.fail(key, "gives " + name + " a second time; keep one");
    given[*idx] = true;
    e.k[*idx] = *sec.number(key) * *si;
  }
}

void read_axis(const toml::table& t, const std::string& file, const std::string& prefix,
               AxisLimits& a) {
  TomlSection sec(t, file, prefix);
  if (auto v = sec.number("max_rate_dps")) a.max_rate_radps = *v * kDeg;
  if (auto v = sec.number("max_accel_dps2")) a.max_accel_radps2 = *v * kDeg;
  auto mn = sec.number("min_deg"), mx = sec.number("max_deg");
  if (mn.has_value() != mx.has_value())
    sec.fail(mn ? "min_deg" : "max_deg",
             "needs its partner (min_deg and max_deg set soft "
             "limits together; leave both out for slip rings)");
  if (mn) {
    a.soft_limited = true;
    a.min_angle_rad = *mn * kDeg;
    a.max_angle_rad = *mx * kDeg;
    if (!(*mn < *mx)) sec.fail("min_deg", "must be below max_deg");
  }
  sec.finish();
}

}  // namespace

Scenario parse_scenario_text(const std::string& text, const std::string& file,
                             const std::filesystem::path& base_dir) {
  const toml::table root = rig::parse_toml(text, file);
  Scenario s = paper_scenario();
  TomlSection top(root, file, "");
  if (auto v = top.string("name")) s.name = *v;

  if (const toml::table* t = top.table("site")) {
    TomlSection sec(*t, file, "site");
    if (auto v = sec.number("latitude_deg")) s.site.latitude_rad = *v * kDeg;
    if (auto v = sec.number("height_m")) s.site.height_m = *v;
    if (auto v = sec.non_negative("gravity_mps2", true)) s.site.gravity_mps2 = *v;
    if (auto v = sec.non_negative("earth_rate_dph")) s.site.earth_rate_radps = *v * kDegPerHour;
    if (auto v = sec.boolean("standard_earth")) {
      s.standard_earth = *v;
      s.write_gravity = s.write_earth_rate = !*v;
    }
    sec.finish();
  }
  if (const toml::table* t = top.table("turntable")) {
    TomlSection sec(*t, file, "turntable");
    if (auto v = sec.string("geometry")) {
      if (*v == "horizontal")
        s.geometry = Geometry::horizontal;
      else if (*v == "vertical")
        s.geometry = Geometry::vertical;
      else
        sec.fail("geometry", "= \"" + *v + "\" is unknown; use \"horizontal\" or \"vertical\"");
    }
    if (auto v = sec.number("base_azimuth_deg")) s.base_azimuth_rad = *v * kDeg;
    if (auto v = sec.non_negative("stop_error_arcsec")) s.stop_error_sigma_rad = *v * kArcsec;
    if (auto v = sec.non_negative("encoder_lsb_deg")) s.encoder_lsb_rad = *v * kDeg;
    if (auto v = sec.number("report_rate_hz")) s.table_report_rate_hz = *v;
    if (auto v = sec.boolean("wrap_angles")) s.wrap_angles = *v;
    if (auto v = sec.non_negative("in_position_window_deg", true))
      for (auto& a : s.axes) a.in_position_window_rad = *v * kDeg;
    for (int i = 0; i < kNumAxes; ++i)
      if (const toml::table* at = sec.table(kAxisNames[i]))
        read_axis(*at, file, std::string("turntable.") + kAxisNames[i], s.axes[i]);
    sec.finish();
  }
  if (const toml::table* t = top.table("imu")) {
    TomlSection sec(*t, file, "imu");
    if (auto v = sec.number("rate_hz")) {
      if (*v < kMinImuRateHz || *v > kMaxImuRateHz)
        sec.fail("rate_hz", "= " + TomlSection::fmt(*v) + " is out of range; use 50 to 2000 Hz");
      s.imu_rate_hz = *v;
    }
    if (const toml::table* et = sec.table("errors")) read_errors(*et, file, s.errors, s.extended);
    if (const toml::table* nt = sec.table("noise")) {
      TomlSection ns(*nt, file, "imu.noise");
      if (auto v = ns.non_negative("gyro_dph")) s.noise.gyro_sigma_1s_radps = *v * kDegPerHour;
      if (auto v = ns.non_negative("accel_ug")) s.noise.accel_sigma_1s_mps2 = *v * kMicroG;
      if (auto v = ns.non_negative("gyro_bias_instability_dph"))
        s.noise.gyro_bias_instability_radps = *v * kDegPerHour;
      if (auto v = ns.non_negative("accel_bias_instability_ug"))
        s.noise.accel_bias_instability_mps2 = *v * kMicroG;
      if (auto v = ns.non_negative("bias_correlation_s", true)) s.noise.bias_correlation_s = *v;
      // (deg/h)/sqrt(h) and ug/sqrt(h): sqrt(1 h) = 60 sqrt(s).
      if (auto v = ns.non_negative("gyro_rate_random_walk_dph_sqrth"))
        s.noise.gyro_rate_random_walk_radps_sqrts = *v * kDegPerHour / 60.0;
      if (auto v = ns.non_negative("accel_rate_random_walk_ug_sqrth"))
        s.noise.accel_rate_random_walk_mps2_sqrts = *v * kMicroG / 60.0;
      if (auto v = ns.non_negative("dtheta_lsb_rad")) s.noise.dtheta_lsb_rad = *v;
      if (auto v = ns.non_negative("dv_lsb_mps")) s.noise.dv_lsb_mps = *v;
      if (auto v = ns.string("convention")) {
        if (*v == "one_second_average")
          s.noise_convention = NoiseConvention::one_second_average;
        else if (*v == "per_sample")
          s.noise_convention = NoiseConvention::per_sample;
        else
          ns.fail("convention",
                  "= \"" + *v + "\" is unknown; use \"one_second_average\" or \"per_sample\"");
      }
      ns.finish();
      if (s.noise_convention == NoiseConvention::per_sample) {
        // sigma of the 1-s average of rate_hz independent samples.
        const double k = 1.0 / std::sqrt(s.imu_rate_hz * 1.0);
        s.noise.gyro_sigma_1s_radps *= k;
        s.noise.accel_sigma_1s_mps2 *= k;
      }
    }
    sec.finish();
  }
  if (const toml::table* t = top.table("plan")) {
    TomlSection sec(*t, file, "plan");
    auto builtin = sec.string("builtin");
    auto pfile = sec.string("file");
    if (builtin && pfile) sec.fail("file", "conflicts with plan.builtin; give one of them");
    if (builtin) {
      if (*builtin != "equal-interval")
        sec.fail("builtin", "= \"" + *builtin + "\" is unknown; use \"equal-interval\"");
      s.plan = equal_interval_plan();
    }
    if (pfile) {
      std::filesystem::path p(*pfile);
      if (p.is_relative()) p = base_dir / p;
      s.plan = read_plan_file(p);
    }
    if (auto v = sec.non_negative("align_s", true)) s.timing.align_s = *v;
    if (auto v = sec.non_negative("dwell_s", true)) s.timing.dwell_s = *v;
    if (auto v = sec.non_negative("rate_dps", true)) s.timing.rate_radps = *v * kDeg;
    if (auto v = sec.non_negative("accel_dps2", true)) s.timing.accel_radps2 = *v * kDeg;
    if (auto v = sec.non_negative("settle_s")) s.timing.settle_s = *v;
    sec.finish();
  }
  if (const toml::table* t = top.table("output")) {
    TomlSection sec(*t, file, "output");
    if (auto v = sec.boolean("write_gravity")) s.write_gravity = *v;
    if (auto v = sec.boolean("write_earth_rate")) s.write_earth_rate = *v;
    sec.finish();
  }
  top.finish();
  validate(s, file);
  return s;
}

Scenario read_scenario_file(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in)
    throw InputError(file.string() +
                     ": cannot open the scenario file; give --scenario paper or a readable "
                     "TOML file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_scenario_text(ss.str(), file.string(), file.parent_path());
}

Scenario load_scenario(const std::string& name_or_file) {
  if (name_or_file == "paper") return paper_scenario();
  return read_scenario_file(name_or_file);
}

void validate(const Scenario& s, const std::string& where) {
  auto bad = [&](const std::string& key, const std::string& what) {
    throw InputError(where + ": " + key + " " + what);
  };
  auto f = [](double v) { return TomlSection::fmt(v); };
  if (!(s.site.latitude_rad >= -kPi / 2 && s.site.latitude_rad <= kPi / 2))
    bad("site.latitude_deg", "= " + f(s.site.latitude_rad / kDeg) + " is outside [-90, 90]");
  if (!(s.site.gravity_mps2 > 0)) bad("site.gravity_mps2", "must be > 0");
  if (!(s.site.earth_rate_radps >= 0)) bad("site.earth_rate_dph", "must be >= 0");
  if (!(s.imu_rate_hz >= kMinImuRateHz && s.imu_rate_hz <= kMaxImuRateHz))
    bad("imu.rate_hz", "= " + f(s.imu_rate_hz) + " is out of range; use 50 to 2000 Hz");
  if (!(s.table_report_rate_hz >= kMinTableReportHz && s.table_report_rate_hz <= s.imu_rate_hz))
    bad("turntable.report_rate_hz",
        "= " + f(s.table_report_rate_hz) + " is out of range; use 10 Hz up to the IMU rate");
  if (!(s.stop_error_sigma_rad >= 0)) bad("turntable.stop_error_arcsec", "must be >= 0");
  if (!(s.encoder_lsb_rad >= 0)) bad("turntable.encoder_lsb_deg", "must be >= 0");
  for (int i = 0; i < kNumAxes; ++i) {
    const std::string p = std::string("turntable.") + kAxisNames[i];
    if (!(s.axes[i].max_rate_radps > 0))
      bad(p + ".max_rate_dps", "= " + f(s.axes[i].max_rate_radps / kDeg) + " must be > 0");
    if (!(s.axes[i].max_accel_radps2 > 0))
      bad(p + ".max_accel_dps2", "= " + f(s.axes[i].max_accel_radps2 / kDeg) + " must be > 0");
  }
  const ImuNoise& n = s.noise;
  if (!(n.gyro_sigma_1s_radps >= 0)) bad("imu.noise.gyro_dph", "must be >= 0");
  if (!(n.accel_sigma_1s_mps2 >= 0)) bad("imu.noise.accel_ug", "must be >= 0");
  if (!(n.gyro_bias_instability_radps >= 0 && n.accel_bias_instability_mps2 >= 0))
    bad("imu.noise.*_bias_instability_*", "must be >= 0");
  if (!(n.bias_correlation_s > 0)) bad("imu.noise.bias_correlation_s", "must be > 0");
  if (!(n.gyro_rate_random_walk_radps_sqrts >= 0 && n.accel_rate_random_walk_mps2_sqrts >= 0))
    bad("imu.noise.*_rate_random_walk_*", "must be >= 0");
  if (!(n.dtheta_lsb_rad >= 0 && n.dv_lsb_mps >= 0)) bad("imu.noise.*_lsb_*", "must be >= 0");
  for (int i = kNumParams; i < kNumTerms; ++i)
    if (!std::isfinite(s.extended[i]))
      bad("imu.errors." + std::string(kTermNames[i]), "must be a finite number");
  if (!(s.extended[tGA] >= 0 && s.extended[tGA] <= 10e-3))
    bad("imu.errors.tGA", "= " + f(s.extended[tGA] * 1e3) +
                              " ms is out of range; the emulator lags the accelerometers by 0 to "
                              "10 ms (tGA_ms in [0, 10])");
  for (int i = Lyx; i <= Lzz; ++i)
    if (!(std::abs(s.extended[i]) <= 0.2))
      bad("imu.errors." + std::string(kTermNames[i]),
          "= " + f(s.extended[i] * 1e3) + " mm is out of range; use |lever arm| <= 200 mm");
  const PlanTiming& t = s.timing;
  for (const auto& [key, v] : {std::pair{"plan.align_s", t.align_s}, {"plan.dwell_s", t.dwell_s}}) {
    if (!(v > 0)) bad(key, "= " + f(v) + " must be > 0");
    if (!(v <= kMaxPlanWindowS))
      bad(key, "= " + f(v) + " s is absurd; a static window is at most " + f(kMaxPlanWindowS) +
                   " s (a day)");
  }
  if (!(t.settle_s <= kMaxPlanWindowS))
    bad("plan.settle_s",
        "= " + f(t.settle_s) + " s is absurd; at most " + f(kMaxPlanWindowS) + " s");
  if (!(t.rate_radps > 0))
    bad("plan.rate_dps", "= " + f(t.rate_radps / kDeg) +
                             " must be > 0 (a negative rate is "
                             "not allowed; give the direction by the sign of the rotation angle)");
  if (!(t.accel_radps2 > 0))
    bad("plan.accel_dps2", "= " + f(t.accel_radps2 / kDeg) + " must be > 0");
  const double min_dps = kMinPlanRateRadps / kDeg;
  if (!(t.rate_radps >= kMinPlanRateRadps))
    bad("plan.rate_dps",
        "= " + f(t.rate_radps / kDeg) + " deg/s is too slow; at least " + f(min_dps) + " deg/s");
  if (!(t.accel_radps2 >= kMinPlanRateRadps))
    bad("plan.accel_dps2", "= " + f(t.accel_radps2 / kDeg) + " deg/s^2 is too low; at least " +
                               f(min_dps) + " deg/s^2");
  if (!(t.settle_s >= 0)) bad("plan.settle_s", "must be >= 0");
  if (s.plan.step_count() == 0) bad("plan", "has no rotations");
  const TimedPlan plan = timed_plan(s.plan, s.timing);
  for (size_t pi = 0; pi < plan.positions.size(); ++pi) {
    const TimedPosition& p = plan.positions[pi];
    for (int a = 0; a < kNumAxes; ++a) {
      const AxisLimits& lim = s.axes[a];
      if (p.angle_rad[a] && lim.soft_limited &&
          (*p.angle_rad[a] < lim.min_angle_rad || *p.angle_rad[a] > lim.max_angle_rad))
        bad("plan position " + std::to_string(pi + 1), std::string(kAxisNames[a]) +
                                                           " angle lies outside turntable." +
                                                           kAxisNames[a] + " soft limits");
    }
    for (const TimedRotation& r : p.rotations) {
      const double rate = r.rate_radps, accel = r.accel_radps2;
      if (!(rate >= kMinPlanRateRadps && accel >= kMinPlanRateRadps))
        bad("plan position " + std::to_string(pi + 1),
            "rotation rate_dps = " + f(rate / kDeg) + ", accel_dps2 = " + f(accel / kDeg) +
                " is too slow; at least " + f(min_dps) + " each");
      if (rate > s.axes[r.axis].max_rate_radps * (1 + 1e-12))
        bad("plan.rate_dps", "= " + f(rate / kDeg) + " exceeds turntable." + kAxisNames[r.axis] +
                                 ".max_rate_dps = " + f(s.axes[r.axis].max_rate_radps / kDeg) +
                                 "; lower it");
    }
  }
}

RunInfo run_info(const Scenario& s) {
  RunInfo info;
  info.site = s.resolved_site();
  info.gravity_given = s.write_gravity;
  info.earth_rate_given = s.write_earth_rate;
  info.geometry = s.geometry;
  info.base_azimuth_rad = s.base_azimuth_rad;
  info.imu_rate_hz = s.imu_rate_hz;
  return info;
}

TurntableConfig turntable_config(const Scenario& s) {
  TurntableConfig c;
  c.geometry = s.geometry;
  c.base_azimuth_rad = s.base_azimuth_rad;
  c.axes = s.axes;
  const double settle_s = timed_plan(s.plan, s.timing).timing.settle_s;
  for (auto& a : c.axes) a.settle_s = settle_s;
  c.stop_error_sigma_rad = s.stop_error_sigma_rad;
  c.encoder_lsb_rad = s.encoder_lsb_rad;
  c.wrap_reported = s.wrap_angles;
  return c;
}

}  // namespace rig::sim
