// The one strict TOML reader: one table at a time; wrong types, values out
// of range, integers a double cannot hold, non-finite numbers and unknown
// keys become rig::InputError "FILE:LINE: KEY what; fix". Used for plan
// files (rig_proto), scenario files (rig_sim) and rigd's configuration
// (rig_daemon). KEY is "plan.dwell_s" (KeyNames::dotted: plan and scenario
// files, whose documentation names keys so) or "[plan] dwell_s"
// (KeyNames::bracketed: rigd.toml, whose documentation names them so).
#pragma once

#include <toml++/toml.h>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <set>
#include <string>

#include "rig/base/input_error.h"

namespace rig {

enum class KeyNames { dotted, bracketed };

class TomlSection {
 public:
  /// `file` names the source in messages; `prefix` is the dotted path of
  /// this table ("" for the root).
  TomlSection(const toml::table& t, std::string file, std::string prefix,
              KeyNames names = KeyNames::dotted)
      : t_(t), file_(std::move(file)), prefix_(std::move(prefix)), names_(names) {}
  /// A table that may be absent (null): every key then reads as absent.
  TomlSection(const toml::table* t, std::string file, std::string prefix,
              KeyNames names = KeyNames::dotted)
      : TomlSection(t ? *t : empty_table(), std::move(file), std::move(prefix), names) {}

  std::string key_path(const std::string& key) const {
    if (prefix_.empty()) return key;
    return names_ == KeyNames::bracketed ? "[" + prefix_ + "] " + key : prefix_ + "." + key;
  }
  /// "file:line: key" for messages.
  std::string where(const std::string& key) const {
    const toml::node* n = t_.get(key);
    std::string w = file_;
    if (n && n->source().begin.line > 0) {
      w.push_back(':');
      w.append(std::to_string(n->source().begin.line));
    }
    w.append(": ");
    w.append(key_path(key));
    return w;
  }
  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw InputError(where(key) + " " + what);
  }

  /// An integer or floating-point value as a double. An integer beyond
  /// +-2^53 is refused: a double no longer holds it exactly (toml++'s
  /// value<double>() is then empty), and no setting needs one.
  std::optional<double> number(const std::string& key) {
    seen_.insert(key);
    const toml::node* n = t_.get(key);
    if (!n) return std::nullopt;
    if (const auto* i = n->as_integer()) {
      constexpr int64_t kExact = int64_t{1} << 53;
      if (i->get() > kExact || i->get() < -kExact)
        fail(key, "= " + std::to_string(i->get()) +
                      " is too large a number (beyond 2^53); give a value in range");
      return static_cast<double>(i->get());
    }
    if (const auto* f = n->as_floating_point()) {
      if (!std::isfinite(f->get())) fail(key, "must be a finite number, not " + fmt(f->get()));
      return f->get();
    }
    fail(key, std::string("must be a number, not a ") + type_name(*n));
  }
  /// A number in [lo, hi], or (lo, hi] when `lo_inclusive` is false
  /// (`unit` for the message).
  std::optional<double> number_in(const std::string& key, double lo, double hi,
                                  const std::string& unit = "", bool lo_inclusive = true) {
    auto v = number(key);
    if (v && !((lo_inclusive ? *v >= lo : *v > lo) && *v <= hi))
      fail(key, "= " + fmt(*v) + " is out of range; use a value in " + (lo_inclusive ? "[" : "(") +
                    fmt(lo) + ", " + fmt(hi) + "]" + (unit.empty() ? "" : " " + unit));
    return v;
  }
  /// A number that must be >= 0 (or > 0 when strictly).
  std::optional<double> non_negative(const std::string& key, bool strictly = false) {
    auto v = number(key);
    if (v && (strictly ? !(*v > 0) : *v < 0))
      fail(key,
           "= " + fmt(*v) + " must be " + (strictly ? "> 0" : ">= 0") + "; give a positive value");
    return v;
  }
  std::optional<bool> boolean(const std::string& key) {
    seen_.insert(key);
    const toml::node* n = t_.get(key);
    if (!n) return std::nullopt;
    if (!n->is_boolean()) fail(key, std::string("must be true or false, not a ") + type_name(*n));
    return n->value<bool>();
  }
  std::optional<std::string> string(const std::string& key) {
    seen_.insert(key);
    const toml::node* n = t_.get(key);
    if (!n) return std::nullopt;
    if (!n->is_string()) fail(key, std::string("must be a string, not a ") + type_name(*n));
    return n->value<std::string>();
  }
  const toml::table* table(const std::string& key) {
    seen_.insert(key);
    const toml::node* n = t_.get(key);
    if (!n) return nullptr;
    if (!n->is_table())
      fail(key, std::string("must be a table [") + key_path(key) + "], not a " + type_name(*n));
    return n->as_table();
  }
  const toml::array* array(const std::string& key) {
    seen_.insert(key);
    const toml::node* n = t_.get(key);
    if (!n) return nullptr;
    if (!n->is_array()) fail(key, std::string("must be an array, not a ") + type_name(*n));
    return n->as_array();
  }
  /// Throws for the first key that was never asked for.
  void finish() const {
    for (auto&& [k, v] : t_) {
      const std::string key(k.str());
      if (seen_.count(key)) continue;
      std::string valid;
      for (const auto& s : seen_) valid += (valid.empty() ? "" : ", ") + s;
      const bool named = prefix_.empty() || names_ == KeyNames::bracketed;
      fail(key, "is not a known key" + std::string(named ? "" : " of [" + prefix_ + "]") +
                    "; remove it or use one of: " + valid);
    }
  }
  const std::string& file() const { return file_; }

  static std::string fmt(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", v);
    return b;
  }

 private:
  static const char* type_name(const toml::node& n) {
    switch (n.type()) {
      case toml::node_type::string:
        return "string";
      case toml::node_type::integer:
        return "integer";
      case toml::node_type::floating_point:
        return "floating-point number";
      case toml::node_type::boolean:
        return "boolean";
      case toml::node_type::table:
        return "table";
      case toml::node_type::array:
        return "array";
      default:
        return "date/time";
    }
  }
  static const toml::table& empty_table() {
    static const toml::table empty;
    return empty;
  }
  const toml::table& t_;
  std::string file_, prefix_;
  KeyNames names_;
  std::set<std::string> seen_;
};

/// Parses TOML text; syntax errors become InputError "file:line:col: ...".
inline toml::table parse_toml(const std::string& text, const std::string& file) {
  try {
    return toml::parse(text, file);
  } catch (const toml::parse_error& e) {
    throw InputError(file + ":" + std::to_string(e.source().begin.line) + ":" +
                     std::to_string(e.source().begin.column) +
                     ": TOML syntax error: " + std::string(e.description()));
  }
}

}  // namespace rig
