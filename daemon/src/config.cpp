#include "rig/daemon/config.h"

#include <toml++/toml.h>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "rig/calib/run_format.h"
#include "rig/daemon/plan_store.h"
#include "rig/daemon/tls.h"
#include "rig/drivers/transport_spec.h"
#include "rig/drivers/turntable_registry.h"

namespace rig::daemon {

namespace {

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

/// Reads one table, refusing keys it does not know.
class Section {
 public:
  Section(const toml::table* t, std::string name, std::string where)
      : t_(t), name_(std::move(name)), where_(std::move(where)) {}

  std::string key_name(const std::string& k) const { return "[" + name_ + "] " + k; }
  [[noreturn]] void fail(const std::string& k, const std::string& fix) const {
    throw InputError(where_ + ": " + key_name(k) + ": " + fix);
  }

  void str(const std::string& k, std::string& out) {
    known_.push_back(k);
    if (!t_) return;
    const auto* n = t_->get(k);
    if (!n) return;
    if (!n->is_string()) fail(k, "must be a string (in double quotes)");
    out = n->value<std::string>().value();
  }
  void flag(const std::string& k, bool& out) {
    known_.push_back(k);
    if (!t_) return;
    const auto* n = t_->get(k);
    if (!n) return;
    if (!n->is_boolean()) fail(k, "must be true or false");
    out = n->as_boolean()->get();
  }
  /// A number > lo (or >= lo when `inclusive`) and <= hi.
  void num(const std::string& k, double& out, double lo, double hi, bool inclusive,
           const std::string& unit) {
    known_.push_back(k);
    if (!t_) return;
    const auto* n = t_->get(k);
    if (!n) return;
    if (!n->is_number())
      fail(k, "must be a number" + (unit.empty() ? std::string() : " (" + unit + ")"));
    const auto d = n->value<double>();
    if (!d) fail(k, "is not representable as a number; use a value in range");
    const double v = *d;
    const bool ok = std::isfinite(v) && (inclusive ? v >= lo : v > lo) && v <= hi;
    if (!ok) {
      std::ostringstream m;
      m << "= " << v << " is out of range; use a value " << (inclusive ? ">= " : "> ") << lo
        << " and <= " << hi << (unit.empty() ? "" : " " + unit);
      fail(k, m.str());
    }
    out = v;
  }
  void finish() const {
    if (!t_) return;
    for (const auto& [k, v] : *t_) {
      const std::string key(k.str());
      if (std::find(known_.begin(), known_.end(), key) == known_.end())
        throw InputError(where_ + ":" + std::to_string(v.source().begin.line) + ": " +
                         key_name(key) + " is not a rigd setting; known keys are " + join(known_));
    }
  }

 private:
  const toml::table* t_;
  std::string name_, where_;
  std::vector<std::string> known_;
};

}  // namespace

Site Config::site() const {
  Site s;
  s.latitude_rad = latitude_deg * kDeg;
  s.height_m = height_m;
  s.gravity_mps2 =
      gravity_mps2 > 0 ? gravity_mps2 : wgs84_normal_gravity(s.latitude_rad, s.height_m);
  s.earth_rate_radps = earth_rate_dph > 0 ? earth_rate_dph * kDegPerHour : kEarthRateWgs84;
  return s;
}

void split_host_port(const std::string& s, const std::string& what, std::string& host,
                     unsigned short& port) {
  const auto bad = [&] {
    throw InputError(what + " \"" + s + "\": use HOST:PORT, e.g. 127.0.0.1:7700 or [::1]:7700");
  };
  const auto colon = s.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == s.size()) bad();
  host = s.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  const std::string p = s.substr(colon + 1);
  if (p.find_first_not_of("0123456789") != std::string::npos || p.size() > 5) bad();
  const long v = std::stol(p);
  if (v > 65535) bad();
  port = static_cast<unsigned short>(v);
}

Config parse_config(const std::string& text, const std::string& where) {
  toml::table root;
  try {
    root = toml::parse(text, where);
  } catch (const toml::parse_error& e) {
    throw InputError(where + ":" + std::to_string(e.source().begin.line) + ": " +
                     std::string(e.description()) + "; fix the TOML syntax");
  }
  Config c;
  c.file = where;
  static const std::set<std::string> tables = {"rig", "site", "plan", "storage", "control", "log"};
  for (const auto& [k, v] : root) {
    const std::string key(k.str());
    if (!tables.count(key) || !v.is_table())
      throw InputError(where + ":" + std::to_string(v.source().begin.line) + ": \"" + key +
                       "\" is not a rigd section; use [rig], [site], [plan], [storage], "
                       "[control] or [log]");
  }
  const auto tab = [&](const char* n) { return root.get_as<toml::table>(n); };

  {
    Section s(tab("rig"), "rig", where);
    s.str("turntable", c.turntable);
    s.str("imu", c.imu);
    s.str("gpio", c.gpio);
    s.num("imu_rate_hz", c.imu_rate_hz, 0.0, 10000.0, false, "Hz");
    s.num("imu_timeout_s", c.imu_timeout_s, 0.0, 60.0, false, "s");
    s.num("table_poll_s", c.table_poll_s, 0.0, 1.0, false, "s");
    s.num("table_rate_hz", c.table_rate_hz, 10.0, 1000.0, true, "Hz");
    s.num("preflight_s", c.preflight_s, 0.0, 600.0, false, "s");
    // Older files' start-up timeout: rigd now starts (READY) without the
    // rig and keeps trying every link, so it has nothing left to time.
    double connect_timeout_s = 0;
    s.num("connect_timeout_s", connect_timeout_s, 0.0, 3600.0, false, "s");
    if (tab("rig") && tab("rig")->contains("connect_timeout_s"))
      c.warnings.push_back(where +
                           ": [rig] connect_timeout_s is no longer used (rigd starts "
                           "without the rig and tries each link every 2 s); remove it");
    s.finish();
    try {
      drivers::check_turntable_spec(c.turntable);
    } catch (const InputError& e) {
      s.fail("turntable", e.what());
    }
    try {
      drivers::parse_can_spec(c.imu);
    } catch (const InputError& e) {
      s.fail("imu", e.what());
    }
    try {
      drivers::parse_gpio_spec(c.gpio);
    } catch (const InputError& e) {
      s.fail("gpio", e.what());
    }
  }
  {
    Section s(tab("site"), "site", where);
    s.num("latitude_deg", c.latitude_deg, -89.0, 89.0, true, "deg (poles excluded)");
    s.num("height_m", c.height_m, -1000.0, 10000.0, true, "m");
    s.num("gravity_mps2", c.gravity_mps2, 9.7, 9.9, true, "m/s^2 (omit for WGS-84 normal gravity)");
    s.num("earth_rate_dph", c.earth_rate_dph, 14.0, 16.0, true, "deg/h (omit for WGS-84)");
    s.num("base_azimuth_deg", c.base_azimuth_deg, -360.0, 360.0, true, "deg");
    s.finish();
  }
  {
    Section s(tab("plan"), "plan", where);
    PlanConfig& p = c.plan;
    std::string plan_dir = c.plan_dir.string();
    s.str("name", p.name);
    s.str("dir", plan_dir);
    s.num("align_s", p.align_s, 0.0, 86400.0, false, "s");
    s.num("dwell_s", p.dwell_s, 0.0, 86400.0, false, "s");
    double rate = p.rate_radps / kDeg, accel = p.accel_radps2 / kDeg,
           move = p.move_rate_radps / kDeg;
    s.num("rate_dps", rate, 0.0, 100.0, false, "deg/s");
    s.num("accel_dps2", accel, 0.0, 1000.0, false, "deg/s^2");
    s.num("move_rate_dps", move, 0.0, 100.0, false, "deg/s");
    s.num("settle_s", p.settle_s, 0.0, 600.0, true, "s");
    s.finish();
    p.rate_radps = rate * kDeg;
    p.accel_radps2 = accel * kDeg;
    p.move_rate_radps = move * kDeg;
    if (plan_dir.empty()) s.fail("dir", "must name the directory of the plan files");
    c.plan_dir = plan_dir;
    if (c.plan_dir.is_relative())
      c.plan_dir = std::filesystem::path(where).parent_path() / plan_dir;
    try {
      load_plan(c.plan_dir, p.name);
    } catch (const InputError& e) {
      s.fail("name", std::string(e.what()) + "; fix the name, [plan] dir or the plan file");
    }
  }
  {
    Section s(tab("storage"), "storage", where);
    std::string dir = c.storage_dir.string();
    s.str("dir", dir);
    s.finish();
    if (dir.empty()) s.fail("dir", "must name a directory for the recorded runs");
    c.storage_dir = dir;
  }
  {
    Section s(tab("control"), "control", where);
    std::string token_file, tls_cert, tls_key;
    s.str("unix", c.unix_socket);
    s.str("tcp", c.tcp);
    s.str("token_file", token_file);
    s.str("tls_cert", tls_cert);
    s.str("tls_key", tls_key);
    s.flag("insecure", c.insecure);
    s.num("idle_timeout_s", c.idle_timeout_s, 0.0, 86400.0, false, "s");
    s.finish();
    c.tls_cert = tls_cert;
    c.tls_key = tls_key;
    c.token_file = token_file;
    if (c.unix_socket.empty() && c.tcp.empty())
      s.fail("unix", "both control listeners are off; set unix (a socket path) or tcp");
    if (c.unix_socket.size() >= 100)
      s.fail("unix", "path is too long for a Unix socket (keep it under 100 characters)");
    if (!c.tcp.empty()) {
      std::string host;
      unsigned short port = 0;
      try {
        split_host_port(c.tcp, "tcp", host, port);
      } catch (const InputError& e) {
        s.fail("tcp", e.what());
      }
      if (token_file.empty())
        s.fail("token_file", "required when tcp is on: name a file holding the access token");
      try {
        c.token = read_token_file(token_file, "[control] token_file");
      } catch (const InputError& e) {
        throw InputError(where + ": " + e.what());
      }
      if (c.token.size() < 8)
        s.fail("token_file", "\"" + token_file + "\" holds no token of 8 characters or more");
      if (tls_cert.empty() != tls_key.empty())
        s.fail(tls_cert.empty() ? "tls_cert" : "tls_key",
               "tls_cert and tls_key go together: set both (PEM certificate and its key)");
      if (tls_cert.empty() && !c.insecure)
        s.fail("tcp",
               "TCP without TLS sends the token in clear: set tls_cert and tls_key (PEM), or "
               "insecure = true for plain TCP on a trusted network");
      if (!tls_cert.empty() && c.insecure)
        s.fail("insecure", "is true while tls_cert is set; remove one of them");
      if (!tls_cert.empty()) {
        try {
          make_server_tls(c.tls_cert, c.tls_key);
        } catch (const InputError& e) {
          throw InputError(where + ": " + e.what());
        }
      }
    } else if (!tls_cert.empty() || !tls_key.empty() || c.insecure) {
      s.fail(!tls_cert.empty()  ? "tls_cert"
             : !tls_key.empty() ? "tls_key"
                                : "insecure",
             "is set but tcp is off; set tcp = \"HOST:PORT\" or remove it");
    }
  }
  {
    Section s(tab("log"), "log", where);
    s.str("level", c.log_level);
    s.finish();
    static const std::set<std::string> levels = {"trace", "debug", "info",
                                                 "warn",  "error", "critical"};
    if (!levels.count(c.log_level))
      s.fail("level", "\"" + c.log_level + "\": use trace, debug, info, warn, error or critical");
  }
  return c;
}

Config load_config(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in)
    throw InputError(file.string() + ": cannot read the configuration (" + std::strerror(errno) +
                     "); copy the commented example " + kExampleConfigPath +
                     " there and edit it, or pass --config FILE");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_config(ss.str(), file.string());
}

}  // namespace rig::daemon
