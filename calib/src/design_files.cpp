#include "rig/calib/design_files.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "rig/base/term_set.h"
#include "rig/base/toml_section.h"
#include "rig/base/units.h"

namespace rig {
namespace {

std::string read_text(const std::filesystem::path& file, const std::string& what) {
  std::ifstream in(file);
  if (!in) throw InputError(file.string() + ": cannot open the " + what + " file; check the path");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

constexpr const char* kAxisNames[base::kNumAxes] = {"outer", "middle", "inner"};
/// The smallest turn a design step makes (rad): a cable wrap below it leaves
/// the axis nothing to do.
constexpr double kMinDesignTurnRad = 90.0 * kDeg;

}  // namespace

double parse_budget(const std::string& text, const std::string& what) {
  const char* b = text.data();
  const char* e = b + text.size();
  double v = 0;
  const auto [p, ec] = std::from_chars(b, e, v);
  const std::string unit(p, e);
  const std::string fix = "; give a duration such as 1200s, 20min or 1.5h";
  if (ec != std::errc() || p == b)
    throw InputError(what + ": '" + text + "' is not a duration" + fix);
  double scale = 0;
  if (unit == "s")
    scale = 1;
  else if (unit == "min")
    scale = 60;
  else if (unit == "h")
    scale = 3600;
  else if (unit.empty())
    throw InputError(what + ": '" + text + "' has no unit" + fix);
  else
    throw InputError(what + ": unknown unit '" + unit + "' in '" + text + "'" + fix);
  const double s = v * scale;
  if (!(std::isfinite(s) && s > 0 && s <= 7 * 86400.0))
    throw InputError(what + ": '" + text +
                     "' is out of range; give more than 0 and at most 7 days" + fix);
  return s;
}

TableFile parse_table_text(const std::string& text, const std::string& where) {
  const toml::table root = parse_toml(text, where);
  TomlSection top(root, where, "");
  TableFile t;
  t.settle_s = top.number_in("settle_s", 0.0, 3600.0, "s");
  for (int a = 0; a < base::kNumAxes; ++a) {
    const toml::table* at = top.table(kAxisNames[a]);
    if (!at) continue;
    TomlSection s(*at, where, kAxisNames[a]);
    TableAxisFile& x = t.axes[a];
    x.moves = s.boolean("moves").value_or(true);
    if (auto v = s.number_in("max_rate_dps", 1e-3, 1000.0, "deg/s")) x.max_rate_radps = *v * kDeg;
    if (auto v = s.number_in("max_accel_dps2", 1e-3, 1000.0, "deg/s^2"))
      x.max_accel_radps2 = *v * kDeg;
    if (auto v = s.number_in("cable_wrap_deg", 0.0, 1e6, "deg", false))
      x.cable_wrap_rad = *v * kDeg;
    s.finish();
    if (!x.moves) {
      for (const char* k : {"max_rate_dps", "max_accel_dps2", "cable_wrap_deg"})
        if (at->contains(k))
          s.fail(k,
                 "contradicts moves = false (an axis that may not move has no motion limits); "
                 "remove one of them");
    } else if (x.cable_wrap_rad && *x.cable_wrap_rad < kMinDesignTurnRad) {
      s.fail("cable_wrap_deg",
             "= " + TomlSection::fmt(*x.cable_wrap_rad / kDeg) + " is " +
                 TomlSection::fmt((kMinDesignTurnRad - *x.cable_wrap_rad) / kDeg) +
                 " deg short of the 90-deg turn a step makes; give at least 90 or moves = false");
    }
  }
  top.finish();
  if (t.moving_axes() < 2) {
    std::string which;
    for (int a = 0; a < base::kNumAxes; ++a)
      if (t.axes[a].moves) which = kAxisNames[a];
    throw InputError(where + ": " + (which.empty() ? "no axis" : "only " + which) +
                     " may move; the 21 terms need turns about two axes, so allow " +
                     std::to_string(2 - t.moving_axes()) + " more (moves = true)");
  }
  return t;
}

TableFile read_table_file(const std::filesystem::path& file) {
  return parse_table_text(read_text(file, "table"), file.string());
}

TargetsFile parse_targets_text(const std::string& text, const std::string& where) {
  const toml::table root = parse_toml(text, where);
  TomlSection top(root, where, "");
  TargetsFile t;
  for (auto&& [k, node] : root) {
    const std::string key(k.str());
    const std::optional<int> i = term_index(key);
    if (!i) {
      std::string names;
      for (const auto& n : kTermNames) names += (names.empty() ? "" : ", ") + std::string(n);
      top.fail(key, "is not a term; use one of " + names);
    }
    const double v = *top.non_negative(key, true);
    t.targets.emplace_back(*i, v * term_unit_si(*i));
  }
  top.finish();
  if (t.targets.empty())
    throw InputError(where +
                     ": no targets; give at least one NAME = value (e.g. Bax = 0.5, in ug)");
  return t;
}

TargetsFile read_targets_file(const std::filesystem::path& file) {
  return parse_targets_text(read_text(file, "targets"), file.string());
}

}  // namespace rig
