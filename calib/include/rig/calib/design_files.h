// rigcal design's inputs (calib/README.md "Designing a plan"): the time
// budget ("1200s", "20min", "1.5h"), the targets file (TOML `NAME = value`,
// the report's engineering units) and the table file (per-axis rate and
// acceleration limits, cable wraps, which axes may move). Strict: a bad
// value, an unknown key or term, limits that contradict each other become
// rig::InputError naming the file, line and key and the fix.
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "rig/base/table_axes.h"

namespace rig {

/// Seconds of "1200s", "20min", "1.5h" (in (0, 7 days]); `what` names the
/// option in messages.
double parse_budget(const std::string& text, const std::string& what = "--budget");

/// One axis of a table file; absent = the scenario's value.
struct TableAxisFile {
  bool moves = true;                       ///< may the design turn it
  std::optional<double> max_rate_radps;    ///< (rad/s)
  std::optional<double> max_accel_radps2;  ///< (rad/s^2)
  std::optional<double> cable_wrap_rad;    ///< |angle| <= this (rad); absent: slip rings
};
struct TableFile {
  std::array<TableAxisFile, base::kNumAxes> axes{};  ///< outer, middle, inner
  std::optional<double> settle_s;                    ///< at rest before in position (s)
  int moving_axes() const {
    int n = 0;
    for (const auto& a : axes) n += a.moves ? 1 : 0;
    return n;
  }
};
TableFile parse_table_text(const std::string& text, const std::string& where);
TableFile read_table_file(const std::filesystem::path& file);

/// Targets: (TermVec index, SI value > 0), in file order, each term once.
struct TargetsFile {
  std::vector<std::pair<int, double>> targets;
};
TargetsFile parse_targets_text(const std::string& text, const std::string& where);
TargetsFile read_targets_file(const std::filesystem::path& file);

}  // namespace rig
