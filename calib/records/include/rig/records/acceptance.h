// Acceptance limits: a unit's specification per term (and per noise
// figure), in the report's engineering units (ppm, arcsec, ug, deg/h;
// deg/sqrt(h), ug/sqrt(Hz)); a term passes when |estimate| + k sigma <=
// limit. Read from an [acceptance] TOML table (rigd.toml or a file per unit
// model, calib/README.md "Acceptance limits"); the result is acceptance.json
// (rig-acceptance/1, proto/rig-run-format.md).
#pragma once

#include <array>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "rig/base/imu_errors.h"
#include "rig/base/toml_section.h"
#include "rig/records/record.h"

namespace rig::records {

/// Noise figures an acceptance table may limit: name, engineering unit,
/// SI value of one engineering unit, the figure it limits (each axis).
struct NoiseLimitKind {
  const char* key;   ///< acceptance key and NoiseFigure::name
  const char* unit;  ///< engineering unit
  double unit_si;    ///< SI value of one engineering unit
  const char* what;
};
inline constexpr std::array<NoiseLimitKind, 2> kNoiseLimitKinds = {{
    {"arw", "deg/sqrt(h)", kDeg / 60.0, "gyro angle random walk"},
    {"vrw", "ug/sqrt(Hz)", kMicroG, "accelerometer velocity random walk"},
}};

struct AcceptanceLimits {
  double k = 2.0;                                      ///< sigmas added to |estimate|
  std::array<std::optional<double>, kNumParams> term;  ///< engineering units
  std::map<std::string, double> noise;                 ///< kNoiseLimitKinds key -> limit
  std::string source;                                  ///< file the limits came from
  bool empty() const;
};

/// Reads k, the 21 term names and the noise figure keys of the [acceptance]
/// table `s`; other keys are left to the caller (TomlSection::finish).
/// Throws InputError "FILE:LINE: [acceptance] KEY what; fix".
AcceptanceLimits read_acceptance_table(TomlSection& s);
/// An acceptance file: TOML holding one [acceptance] table and nothing else.
AcceptanceLimits parse_acceptance_text(const std::string& text, const std::string& file);
/// Reads `file` (InputError when it cannot be read).
AcceptanceLimits load_acceptance_file(const std::filesystem::path& file);

struct AcceptanceTerm {
  std::string name, unit;
  std::optional<double> estimate, sigma;  ///< engineering units; none = not measured
  double limit = 0, margin = 0;           ///< margin = limit - (|estimate| + k sigma)
  bool pass = false;
  /// A measured noise figure's source: "allan" (the run's Allan deviation,
  /// preferred) or "solver" (its noise density); "" otherwise.
  std::string figure_source = {};
};

struct Acceptance {
  double k = 2.0;
  bool pass = false;
  std::string source;
  std::vector<AcceptanceTerm> terms;
};

/// Checks every limited term and noise figure (a limited figure not
/// measured fails; a figure from the Allan deviation wins over the
/// solver's density of the same name). `value`, `sigma` and `noise` in SI.
Acceptance evaluate_acceptance(const AcceptanceLimits& limits, const ParamVec& value,
                               const ParamVec& sigma, const std::vector<NoiseFigure>& noise);

/// The rig-acceptance/1 document.
nlohmann::json acceptance_json(const Acceptance& a);
/// A table for people: one line per term with its margin, then the verdict.
std::string acceptance_text(const Acceptance& a);
/// The table of a rig-acceptance/1 document (rigctl result); "" when it is not one.
std::string acceptance_text(const nlohmann::json& doc);

}  // namespace rig::records
