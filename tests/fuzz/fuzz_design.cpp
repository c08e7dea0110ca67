// libFuzzer harness: rigcal design's inputs (rig/calib/design_files.h) — the
// same bytes as a table file, a targets file and a --budget value. Bad
// input must come back as rig::InputError with a message; what parses must
// be in range (limits positive, at least two axes that may move, targets of
// known terms > 0, budgets in (0, 7 days]). Anything else escaping is a
// finding.
#include <cmath>
#include <cstdint>
#include <string>

#include "fuzz_check.h"
#include "rig/base/input_error.h"
#include "rig/base/term_set.h"
#include "rig/calib/design_files.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const rig::TableFile t = rig::parse_table_text(text, "fuzz-table.toml");
    FUZZ_CHECK(t.moving_axes() >= 2);
    for (const auto& a : t.axes) {
      if (a.max_rate_radps) FUZZ_CHECK(*a.max_rate_radps > 0 && std::isfinite(*a.max_rate_radps));
      if (a.max_accel_radps2) FUZZ_CHECK(*a.max_accel_radps2 > 0);
      if (a.cable_wrap_rad) FUZZ_CHECK(a.moves && *a.cable_wrap_rad >= 0.5 * 3.14159);
    }
  } catch (const rig::InputError& e) {
    FUZZ_CHECK(*e.what() != '\0');
  }
  try {
    const rig::TargetsFile t = rig::parse_targets_text(text, "fuzz-targets.toml");
    FUZZ_CHECK(!t.targets.empty());
    for (const auto& [i, v] : t.targets) {
      FUZZ_CHECK(i >= 0 && i < rig::kNumTerms);
      FUZZ_CHECK(v > 0 && std::isfinite(v));
    }
  } catch (const rig::InputError& e) {
    FUZZ_CHECK(*e.what() != '\0');
  }
  try {
    const double s = rig::parse_budget(text);
    FUZZ_CHECK(s > 0 && s <= 7 * 86400.0);
  } catch (const rig::InputError& e) {
    FUZZ_CHECK(*e.what() != '\0');
  }
  return 0;
}
