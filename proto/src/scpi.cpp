#include "rig/proto/scpi.h"

#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace rig::proto::scpi {

namespace {

bool printable(std::string_view s) {
  for (char c : s)
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7E) return false;
  return true;
}

std::string shown(std::string_view s) {
  std::string out;
  for (char c : s.substr(0, 40)) {
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u <= 0x7E) {
      out += c;
    } else {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02X", u);
      out += b;
    }
  }
  if (s.size() > 40) out += "...";
  return "\"" + out + "\"";
}

/// Splits at `sep` outside double quotes; throws on an unterminated string.
std::vector<std::string_view> split_outside_quotes(std::string_view s, char sep) {
  std::vector<std::string_view> out;
  bool in_string = false;
  size_t start = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '"')
      in_string = !in_string;  // "" inside a string toggles twice
    else if (s[i] == sep && !in_string) {
      out.push_back(s.substr(start, i - start));
      start = i + 1;
    }
  }
  if (in_string) throw ParseError("unterminated string in " + shown(s));
  out.push_back(s.substr(start));
  return out;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

bool is_vowel(char c) {
  c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return c == 'A' || c == 'E' || c == 'I' || c == 'O' || c == 'U';
}

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (std::toupper(static_cast<unsigned char>(a[i])) !=
        std::toupper(static_cast<unsigned char>(b[i])))
      return false;
  return true;
}

}  // namespace

std::string_view mode_word(Mode m) {
  switch (m) {
    case Mode::position:
      return "POS";
    case Mode::rate:
      return "RATE";
    case Mode::off:
      break;
  }
  return "OFF";
}

std::string_view mode_keyword(Mode m) {
  switch (m) {
    case Mode::position:
      return "POSITION";
    case Mode::rate:
      return "RATE";
    case Mode::off:
      break;
  }
  return "OFF";
}

std::string format_number(double v) {
  if (!std::isfinite(v)) throw std::invalid_argument("SCPI number: not finite");
  char b[400];                                           // DBL_MAX has 309 digits before the point
  std::snprintf(b, sizeof b, "%.9f", v == 0 ? 0.0 : v);  // no "-0.000000000"
  return b;
}

std::string mode_unit(int axis, Mode m) {
  return ":MODE:" + std::string(mode_keyword(m)) + " " + std::to_string(axis_number(axis));
}
std::string demand_position_unit(int axis, double deg) {
  return ":DEMAND:POSITION " + std::to_string(axis_number(axis)) + "," + format_number(deg);
}
std::string demand_rate_unit(int axis, double deg_s) {
  return ":DEMAND:RATE " + std::to_string(axis_number(axis)) + "," + format_number(deg_s);
}
std::string interlock_unit(int axis, bool close) {
  return std::string(close ? ":INTERLOCK:CLOSE " : ":INTERLOCK:OPEN ") +
         std::to_string(axis_number(axis));
}
std::string limit_rate_unit(int axis, Mode m, double deg_s) {
  return ":LIMIT:" + std::string(mode_keyword(m)) + ":RATE " + std::to_string(axis_number(axis)) +
         "," + format_number(deg_s);
}
std::string limit_acceleration_unit(int axis, Mode m, double deg_s2) {
  return ":LIMIT:" + std::string(mode_keyword(m)) + ":ACCELERATION " +
         std::to_string(axis_number(axis)) + "," + format_number(deg_s2);
}
std::string watchdog_unit(int ms) {
  return ":SYSTEM:WATCHDOG " + std::to_string(ms);
}
std::string axis_query(int axis) {
  return ":READ:AXIS? " + std::to_string(axis_number(axis));
}
std::string line(const std::vector<std::string>& units) {
  std::string out;
  for (const auto& u : units) {
    if (!out.empty()) out += ';';
    out += u;
  }
  out += '\n';
  return out;
}

std::vector<std::string_view> split_units(std::string_view reply) {
  return split_outside_quotes(reply, ';');
}
std::vector<std::string_view> split_fields(std::string_view unit) {
  return split_outside_quotes(unit, ',');
}

double parse_number(std::string_view s) {
  // Grammar first (from_chars alone would take "inf", "nan", hex floats).
  size_t i = 0;
  if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
  size_t digits = 0;
  while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i]))) ++i, ++digits;
  if (i < s.size() && s[i] == '.') {
    ++i;
    while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i]))) ++i, ++digits;
  }
  if (digits == 0) throw ParseError("not a number: " + shown(s));
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    ++i;
    if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
    size_t exp_digits = 0;
    while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i]))) ++i, ++exp_digits;
    if (exp_digits == 0) throw ParseError("not a number (exponent): " + shown(s));
  }
  if (i != s.size()) throw ParseError("not a number: " + shown(s));
  std::string_view t = s.front() == '+' ? s.substr(1) : s;
  double v = 0;
  const auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
  if (ec != std::errc() || p != t.data() + t.size() || !std::isfinite(v))
    throw ParseError("number out of range: " + shown(s));
  return v;
}

long parse_integer(std::string_view s, long lo, long hi) {
  std::string_view t = !s.empty() && s.front() == '+' ? s.substr(1) : s;
  if (!t.empty() && t.front() == '+') throw ParseError("not an integer: " + shown(s));
  if (s.size() > 1 && s.front() == '+' && t.front() == '-')
    throw ParseError("not an integer: " + shown(s));
  long v = 0;
  const auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
  if (t.empty() || ec != std::errc() || p != t.data() + t.size() || (t[0] == '-' && t.size() == 1))
    throw ParseError("not an integer: " + shown(s));
  if (v < lo || v > hi)
    throw ParseError("integer " + std::to_string(v) + " outside " + std::to_string(lo) + ".." +
                     std::to_string(hi));
  return v;
}

std::string parse_string(std::string_view s) {
  if (s.size() < 2 || s.front() != '"' || s.back() != '"')
    throw ParseError("not a quoted string: " + shown(s));
  std::string out;
  for (size_t i = 1; i + 1 < s.size(); ++i) {
    if (s[i] == '"') {
      if (i + 2 >= s.size() || s[i + 1] != '"') throw ParseError("stray quote in " + shown(s));
      ++i;
    }
    out += s[i];
  }
  if (!printable(out)) throw ParseError("control character in string " + shown(s));
  return out;
}

std::string quote(std::string_view s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

std::string ErrorEntry::to_string() const {
  return std::to_string(code) + "," + quote(text);
}

ErrorEntry parse_error(std::string_view unit) {
  const auto f = split_fields(unit);
  if (f.size() != 2) throw ParseError("error entry is not <code>,\"<text>\": " + shown(unit));
  ErrorEntry e;
  e.code = static_cast<int>(parse_integer(f[0], -32768, 32767));
  e.text = parse_string(f[1]);
  return e;
}

bool Identity::speaks_protocol() const {
  size_t at = 0;
  while ((at = firmware.find(kProtocolToken, at)) != std::string::npos) {
    const size_t end = at + kProtocolToken.size();
    const bool starts = at == 0 || firmware[at - 1] == ' ';
    const bool ends = end == firmware.size() || firmware[end] == ' ';
    if (starts && ends) return true;
    at = end;
  }
  return false;
}

Identity parse_identity(std::string_view unit) {
  if (!printable(unit)) throw ParseError("*IDN? reply has control characters: " + shown(unit));
  const auto f = split_fields(unit);
  if (f.size() != 4)
    throw ParseError("*IDN? reply has " + std::to_string(f.size()) +
                     " fields, expected MANUFACTURER,MODEL,SERIAL,FIRMWARE: " + shown(unit));
  Identity id{std::string(trim(f[0])), std::string(trim(f[1])), std::string(trim(f[2])),
              std::string(trim(f[3]))};
  if (id.manufacturer.empty() || id.model.empty() || id.firmware.empty())
    throw ParseError("*IDN? reply has an empty manufacturer, model or firmware field: " +
                     shown(unit));
  return id;
}

AxisReply parse_axis(std::string_view unit) {
  const auto f = split_fields(unit);
  if (f.size() != 6)
    throw ParseError(
        ":READ:AXIS? reply has " + std::to_string(f.size()) +
        " fields, expected 6 (position,rate,mode,status,fault,\"text\"): " + shown(unit));
  AxisReply a;
  auto field = [&](const char* name, auto&& parse) {
    try {
      parse();
    } catch (const ParseError& e) {
      throw ParseError(std::string(":READ:AXIS? ") + name + ": " + e.what());
    }
  };
  field("position", [&] { a.position_deg = parse_number(f[0]); });
  field("rate", [&] { a.rate_deg_s = parse_number(f[1]); });
  field("mode", [&] {
    if (f[2] == "POS")
      a.mode = Mode::position;
    else if (f[2] == "RATE")
      a.mode = Mode::rate;
    else if (f[2] == "OFF")
      a.mode = Mode::off;
    else
      throw ParseError("not POS, RATE or OFF: " + shown(f[2]));
  });
  field("status", [&] { a.status = static_cast<unsigned>(parse_integer(f[3], 0, 255)); });
  field("fault", [&] { a.fault = static_cast<unsigned>(parse_integer(f[4], 0, 65535)); });
  field("fault text", [&] { a.fault_text = parse_string(f[5]); });
  return a;
}

Safety parse_safety(std::string_view unit) {
  const auto f = split_fields(unit);
  if (f.size() != 3)
    throw ParseError(":SYSTEM:SAFETY? reply is not <estop>,<door>,<watchdog>: " + shown(unit));
  Safety s;
  s.estop = parse_integer(f[0], 0, 1) != 0;
  s.door_closed = parse_integer(f[1], 0, 1) != 0;
  s.watchdog_lapsed = parse_integer(f[2], 0, 1) != 0;
  return s;
}

ProgramUnit parse_unit(std::string_view unit) {
  std::string_view u = trim(unit);
  if (u.empty()) throw ParseError("empty program unit");
  if (!printable(u)) throw ParseError("control character in " + shown(u));
  const size_t sp = u.find_first_of(" \t");
  std::string_view head = u.substr(0, sp);
  ProgramUnit p;
  if (!head.empty() && head.back() == '?') {
    p.query = true;
    head.remove_suffix(1);
  }
  if (head.empty()) throw ParseError("no header in " + shown(u));
  if (head.front() == '*') {
    std::string k;
    for (char c : head) k += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    if (k.size() < 2) throw ParseError("bad common header " + shown(u));
    for (size_t i = 1; i < k.size(); ++i)
      if (!std::isalpha(static_cast<unsigned char>(k[i])))
        throw ParseError("bad common header " + shown(u));
    p.header.push_back(k);
  } else {
    if (head.front() != ':') throw ParseError("header does not start with ':' in " + shown(u));
    head.remove_prefix(1);
    size_t start = 0;
    for (size_t i = 0; i <= head.size(); ++i) {
      if (i < head.size() && head[i] != ':') continue;
      const std::string_view k = head.substr(start, i - start);
      if (k.empty()) throw ParseError("empty keyword in " + shown(u));
      std::string up;
      for (char c : k) {
        if (!std::isalpha(static_cast<unsigned char>(c)))
          throw ParseError("bad keyword " + shown(k));
        up += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      }
      p.header.push_back(up);
      start = i + 1;
    }
  }
  if (sp != std::string_view::npos) {
    const std::string_view rest = trim(u.substr(sp));
    if (!rest.empty())
      for (auto f : split_fields(rest)) {
        const auto t = trim(f);
        if (t.empty()) throw ParseError("empty parameter in " + shown(u));
        p.params.emplace_back(t);
      }
  }
  return p;
}

bool keyword_matches(std::string_view got, std::string_view long_form) {
  if (iequals(got, long_form)) return true;
  if (long_form.size() <= 4) return false;
  const size_t n = is_vowel(long_form[3]) ? 3 : 4;
  return iequals(got, long_form.substr(0, n));
}

bool header_is(const ProgramUnit& u, std::string_view path) {
  size_t k = 0, start = 0;
  for (size_t i = 0; i <= path.size(); ++i) {
    if (i < path.size() && path[i] != ':') continue;
    if (k >= u.header.size() || !keyword_matches(u.header[k], path.substr(start, i - start)))
      return false;
    ++k;
    start = i + 1;
  }
  return k == u.header.size();
}

}  // namespace rig::proto::scpi
