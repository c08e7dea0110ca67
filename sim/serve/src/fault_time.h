// The "BODY@T" form every emulated turntable's --turntable-fault string
// shares: the fault, then the simulated time it fires at.
#pragma once

#include <cmath>
#include <cstdlib>
#include <string>
#include <string_view>

namespace rig::sim::serve {

/// Splits `s` at its last '@' into the fault's body and its time T
/// (simulated seconds, finite, >= 0). Returns "" or why it cannot.
inline std::string split_fault_time(std::string_view s, std::string_view& body, double& at_s) {
  const size_t at = s.rfind('@');
  if (at == std::string_view::npos) return "no @T";
  const std::string t(s.substr(at + 1));
  char* end = nullptr;
  at_s = std::strtod(t.c_str(), &end);
  if (t.empty() || *end != '\0' || !(at_s >= 0) || !std::isfinite(at_s))
    return "time \"" + t + "\" is not >= 0";
  body = s.substr(0, at);
  return "";
}

}  // namespace rig::sim::serve
