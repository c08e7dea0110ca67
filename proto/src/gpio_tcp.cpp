// rig-gpio/1 lines; see gpio_tcp.h and proto/gpio-tcp.md.
#include "rig/proto/gpio_tcp.h"

#include <charconv>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <vector>

namespace rig::proto::gpio {

namespace {
std::vector<std::string_view> fields(std::string_view line) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && line[i] == ' ') ++i;
    const size_t j = line.find(' ', i);
    const size_t e = j == std::string_view::npos ? line.size() : j;
    if (e > i) out.push_back(line.substr(i, e - i));
    i = e;
  }
  return out;
}
std::optional<bool> level(std::string_view v) {
  if (v == "1") return true;
  if (v == "0") return false;
  return std::nullopt;
}
}  // namespace

std::string format_state(const State& s) {
  char b[kMaxLine];
  std::snprintf(
      b, sizeof b,
      "state seq=%" PRIu64 " estop=%d interlock=%d ready=%d t_s=%.9g mono_ns=%" PRId64 "\n", s.seq,
      s.levels.estop ? 1 : 0, s.levels.interlock ? 1 : 0, s.levels.ready ? 1 : 0, s.t_s, s.mono_ns);
  return b;
}

std::string format_set(const Set& s) {
  std::string out = "set";
  if (s.estop) out += *s.estop ? " estop=1" : " estop=0";
  if (s.interlock) out += *s.interlock ? " interlock=1" : " interlock=0";
  if (s.ready) out += *s.ready ? " ready=1" : " ready=0";
  return out + "\n";
}

std::optional<State> parse_state(std::string_view line) {
  const auto f = fields(line);
  if (f.empty() || f[0] != "state") return std::nullopt;
  State s;
  int seen = 0;
  for (size_t i = 1; i < f.size(); ++i) {
    const size_t eq = f[i].find('=');
    if (eq == std::string_view::npos) return std::nullopt;
    const auto k = f[i].substr(0, eq), v = f[i].substr(eq + 1);
    const char* b = v.data();
    const char* e = v.data() + v.size();
    if (k == "seq") {
      if (std::from_chars(b, e, s.seq).ptr != e) return std::nullopt;
    } else if (k == "mono_ns") {
      if (std::from_chars(b, e, s.mono_ns).ptr != e) return std::nullopt;
    } else if (k == "t_s") {
      const std::string tmp(v);
      char* end = nullptr;
      s.t_s = std::strtod(tmp.c_str(), &end);
      if (tmp.empty() || *end != '\0') return std::nullopt;
    } else if (k == "estop" || k == "interlock" || k == "ready") {
      const auto l = level(v);
      if (!l) return std::nullopt;
      (k == "estop" ? s.levels.estop : k == "interlock" ? s.levels.interlock : s.levels.ready) = *l;
      ++seen;
    }  // unknown keys: ignored (later minor versions may add some)
  }
  if (seen != 3) return std::nullopt;
  return s;
}

std::optional<Set> parse_set(std::string_view line, std::string& error) {
  const auto f = fields(line);
  if (f.empty() || f[0] != "set") {
    error = "unknown request \"" + std::string(line.substr(0, 40)) +
            "\"; send: set estop=0|1 interlock=0|1 ready=0|1";
    return std::nullopt;
  }
  Set s;
  if (f.size() == 1) {
    error = "set: no line given; send e.g. set estop=1";
    return std::nullopt;
  }
  for (size_t i = 1; i < f.size(); ++i) {
    const size_t eq = f[i].find('=');
    const auto k = f[i].substr(0, eq);
    const auto l = eq == std::string_view::npos ? std::nullopt : level(f[i].substr(eq + 1));
    std::optional<bool>* dst = k == "estop"       ? &s.estop
                               : k == "interlock" ? &s.interlock
                               : k == "ready"     ? &s.ready
                                                  : nullptr;
    if (!dst) {
      error = "set: \"" + std::string(k) + "\" is not a line; use estop, interlock or ready";
      return std::nullopt;
    }
    if (!l) {
      error = "set: " + std::string(k) + " needs =0 or =1";
      return std::nullopt;
    }
    *dst = *l;
  }
  return s;
}

}  // namespace rig::proto::gpio
