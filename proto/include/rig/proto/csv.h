// Number formatting and parsing for the rig-run/1 text files: shortest
// round-trip doubles (std::to_chars / std::from_chars), no locale.
#pragma once

#include <charconv>
#include <string>
#include <string_view>

namespace rig {

/// Appends the shortest text that reads back as exactly x.
inline void append_double(std::string& out, double x) {
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, x);
  out.append(buf, r.ptr);
}

/// Parses a whole field as a finite double; false on anything else
/// (empty, trailing junk, nan, inf).
bool parse_finite_double(std::string_view field, double& out);

}  // namespace rig
