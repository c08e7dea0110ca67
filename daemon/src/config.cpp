#include "rig/daemon/config.h"

#include <toml++/toml.h>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "rig/base/host_port.h"
#include "rig/base/input_error.h"
#include "rig/base/toml_section.h"
#include "rig/daemon/plan_store.h"
#include "rig/daemon/tls.h"
#include "rig/drivers/transport_spec.h"
#include "rig/drivers/turntable_registry.h"
#include "rig/proto/imu_decoder.h"
#include "rig/proto/plan.h"

namespace rig::daemon {

namespace {

/// rigd.toml's sections are read by the one strict TOML reader; these
/// keep a key's default when it is absent.
TomlSection section(const toml::table& root, const char* name, const std::string& where) {
  return TomlSection(root.get_as<toml::table>(name), where, name, KeyNames::bracketed);
}
void str(TomlSection& s, const std::string& k, std::string& out) {
  if (auto v = s.string(k)) out = *v;
}
void flag(TomlSection& s, const std::string& k, bool& out) {
  if (auto v = s.boolean(k)) out = *v;
}
/// A number > lo (or >= lo when `inclusive`) and <= hi.
void num(TomlSection& s, const std::string& k, double& out, double lo, double hi, bool inclusive,
         const std::string& unit) {
  if (auto v = s.number_in(k, lo, hi, unit, inclusive)) out = *v;
}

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

Config parse_config(const std::string& text, const std::string& where) {
  const toml::table root = parse_toml(text, where);
  Config c;
  c.file = where;
  static const std::set<std::string> tables = {"rig",        "site",       "plan", "storage",
                                               "control",    "http",       "log",  "records",
                                               "acceptance", "calibration"};
  for (const auto& [k, v] : root) {
    const std::string key(k.str());
    if (!tables.count(key) || !v.is_table())
      throw InputError(where + ":" + std::to_string(v.source().begin.line) + ": \"" + key +
                       "\" is not a rigd section; use [rig], [site], [plan], [storage], "
                       "[control], [calibration], [http], [log], [records] or [acceptance]");
  }
  {
    TomlSection s = section(root, "rig", where);
    str(s, "turntable", c.turntable);
    str(s, "imu", c.imu);
    str(s, "gpio", c.gpio);
    std::string imu_dbc, imu_map;
    str(s, "imu_dbc", imu_dbc);
    str(s, "imu_map", imu_map);
    num(s, "imu_rate_hz", c.imu_rate_hz, 0.0, 10000.0, false, "Hz");
    num(s, "imu_timeout_s", c.imu_timeout_s, 0.0, 60.0, false, "s");
    num(s, "table_poll_s", c.table_poll_s, 0.0, 1.0, false, "s");
    num(s, "table_rate_hz", c.table_rate_hz, 10.0, 1000.0, true, "Hz");
    num(s, "table_response_timeout_s", c.table_response_timeout_s, 0.005, 10.0, true, "s");
    num(s, "preflight_s", c.preflight_s, 0.0, 600.0, false, "s");
    // Older files' start-up timeout: rigd now starts (READY) without the
    // rig and keeps trying every link, so it has nothing left to time.
    double connect_timeout_s = -1;
    num(s, "connect_timeout_s", connect_timeout_s, 0.0, 3600.0, false, "s");
    if (connect_timeout_s >= 0)
      c.warnings.push_back(where +
                           ": [rig] connect_timeout_s is no longer used (rigd starts "
                           "without the rig and tries each link every 2 s); remove it");
    s.finish();
    try {
      drivers::check_turntable_spec(c.turntable);
    } catch (const InputError& e) {
      s.fail("turntable", std::string("is invalid: ") + e.what());
    }
    try {
      drivers::parse_can_spec(c.imu);
    } catch (const InputError& e) {
      s.fail("imu", std::string("is invalid: ") + e.what());
    }
    try {
      drivers::parse_gpio_spec(c.gpio);
    } catch (const InputError& e) {
      s.fail("gpio", std::string("is invalid: ") + e.what());
    }
    auto near_config = [&](const std::string& p) -> std::filesystem::path {
      if (p.empty() || std::filesystem::path(p).is_absolute()) return p;
      return std::filesystem::path(where).parent_path() / p;
    };
    c.imu_dbc = near_config(imu_dbc);
    c.imu_map = near_config(imu_map);
    if (imu_dbc.empty() != imu_map.empty())
      s.fail(imu_dbc.empty() ? "imu_map" : "imu_dbc",
             "is set without " + std::string(imu_dbc.empty() ? "imu_dbc" : "imu_map") +
                 ": a DBC file and its IMU map go together; set both or neither");
    try {
      proto::imu::load_imu_decoder({c.imu_dbc, c.imu_map});
    } catch (const InputError& e) {
      throw InputError(where + ": [rig] imu_dbc / imu_map: " + e.what());
    }
  }
  {
    TomlSection s = section(root, "site", where);
    num(s, "latitude_deg", c.latitude_deg, -89.0, 89.0, true, "deg (poles excluded)");
    num(s, "height_m", c.height_m, -1000.0, 10000.0, true, "m");
    num(s, "gravity_mps2", c.gravity_mps2, 9.7, 9.9, true,
        "m/s^2 (omit for WGS-84 normal gravity)");
    num(s, "earth_rate_dph", c.earth_rate_dph, 14.0, 16.0, true, "deg/h (omit for WGS-84)");
    num(s, "base_azimuth_deg", c.base_azimuth_deg, -360.0, 360.0, true, "deg");
    s.finish();
  }
  {
    TomlSection s = section(root, "plan", where);
    PlanConfig& p = c.plan;
    std::string plan_dir = c.plan_dir.string();
    str(s, "name", p.name);
    str(s, "dir", plan_dir);
    num(s, "align_s", p.align_s, 0.0, kMaxPlanWindowS, false, "s");
    num(s, "dwell_s", p.dwell_s, 0.0, kMaxPlanWindowS, false, "s");
    double rate = p.rate_radps / kDeg, accel = p.accel_radps2 / kDeg,
           move = p.move_rate_radps / kDeg;
    num(s, "rate_dps", rate, 0.0, 100.0, false, "deg/s");
    num(s, "accel_dps2", accel, 0.0, 1000.0, false, "deg/s^2");
    num(s, "move_rate_dps", move, 0.0, 100.0, false, "deg/s");
    num(s, "settle_s", p.settle_s, 0.0, 600.0, true, "s");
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
      s.fail("name", std::string("is invalid: ") + e.what() +
                         "; fix the name, [plan] dir or the plan file");
    }
  }
  {
    TomlSection s = section(root, "storage", where);
    std::string dir = c.storage_dir.string();
    str(s, "dir", dir);
    flag(s, "capture", c.capture);
    s.finish();
    if (dir.empty()) s.fail("dir", "must name a directory for the recorded runs");
    c.storage_dir = dir;
  }
  {
    TomlSection s = section(root, "control", where);
    std::string token_file, tls_cert, tls_key;
    str(s, "unix", c.unix_socket);
    str(s, "tcp", c.tcp);
    str(s, "token_file", token_file);
    str(s, "tls_cert", tls_cert);
    str(s, "tls_key", tls_key);
    flag(s, "insecure", c.insecure);
    num(s, "idle_timeout_s", c.idle_timeout_s, 0.0, 86400.0, false, "s");
    s.finish();
    c.tls_cert = tls_cert;
    c.tls_key = tls_key;
    c.token_file = token_file;
    if (c.unix_socket.empty() && c.tcp.empty())
      s.fail("unix", "and tcp are both off; set unix (a socket path) or tcp");
    if (c.unix_socket.size() >= 100)
      s.fail("unix", "is too long for a Unix socket path (keep it under 100 characters)");
    if (!c.tcp.empty()) {
      try {
        parse_host_port(c.tcp, "tcp", PortZero::any_free);
      } catch (const InputError& e) {
        s.fail("tcp", std::string("is invalid: ") + e.what());
      }
      if (token_file.empty())
        s.fail("token_file", "is required when tcp is on: name a file holding the access token");
      try {
        c.token = read_token_file(token_file, "[control] token_file");
      } catch (const InputError& e) {
        throw InputError(where + ": " + e.what());
      }
      if (c.token.size() < 8)
        s.fail("token_file",
               "names \"" + token_file + "\", which holds no token of 8 characters or more");
      if (tls_cert.empty() != tls_key.empty())
        s.fail(
            tls_cert.empty() ? "tls_cert" : "tls_key",
            "is missing: tls_cert and tls_key go together, set both (PEM certificate and its key)");
      if (tls_cert.empty() && !c.insecure)
        s.fail(
            "tcp",
            "is on without TLS, which sends the token in clear: set tls_cert and tls_key (PEM), or "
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
    TomlSection s = section(root, "records", where);
    str(s, "url", c.records_url);
    s.finish();
  }
  {
    // Limits for every unit, and a directory of per-model files (MODEL.toml).
    TomlSection s = section(root, "acceptance", where);
    c.acceptance = records::read_acceptance_table(s);
    std::string dir;
    str(s, "dir", dir);
    s.finish();
    if (!dir.empty()) {
      c.acceptance_dir = dir;
      if (c.acceptance_dir.is_relative())
        c.acceptance_dir = std::filesystem::path(where).parent_path() / dir;
    }
  }
  {
    TomlSection s = section(root, "http", where);
    str(s, "listen", c.http_listen);
    flag(s, "public", c.http_public);
    num(s, "sessions", c.http_sessions, 1.0, 1024.0, true, "connections");
    num(s, "idle_timeout_s", c.http_idle_timeout_s, 0.0, 3600.0, false, "s");
    s.finish();
    if (c.http_sessions != std::floor(c.http_sessions))
      s.fail("sessions", "must be a whole number of connections");
    if (!c.http_listen.empty()) {
      HostPort hp;
      try {
        hp = parse_host_port(c.http_listen, "listen", PortZero::any_free);
      } catch (const InputError& e) {
        s.fail("listen", std::string("is invalid: ") + e.what());
      }
      const bool loopback = hp.host == "::1" || hp.host.rfind("127.", 0) == 0;
      if (!loopback && !c.http_public)
        s.fail("listen", "= \"" + c.http_listen +
                             "\" is not a loopback address; the page has no login: use "
                             "127.0.0.1:PORT, or set public = true to serve it to the network");
    } else if (c.http_public) {
      s.fail("public", "is set but listen is off; set listen = \"HOST:PORT\" or remove it");
    }
  }
  {
    TomlSection s = section(root, "calibration", where);
    std::string terms = c.calibration_terms.str();
    str(s, "terms", terms);
    const std::optional<std::string> method = s.string("method");
    const toml::array* methods = s.array("methods");
    s.finish();
    try {
      c.calibration_terms = TermSet::parse(terms, "terms");
    } catch (const InputError& e) {
      s.fail("terms", std::string("= \"") + terms + "\": " + e.what());
    }
    if (method && methods)
      s.fail("methods",
             "is set together with method; keep one (method = \"kalman\" for one estimator, "
             "methods = [\"kalman\", \"systematic\"] for several, the first writing "
             "calibration.json)");
    const char* known =
        "use \"systematic\" (the slope method) or \"kalman\" (the Kalman "
        "filter over all samples)";
    if (method) {
      if (*method != "systematic" && *method != "kalman")
        s.fail("method", "= \"" + *method + "\" is unknown; " + known);
      c.calibration_methods = {*method};
    }
    if (methods) {
      c.calibration_methods.clear();
      for (const toml::node& n : *methods) {
        const std::optional<std::string> m = n.value<std::string>();
        if (!n.is_string() || !m)
          s.fail("methods", "must hold strings, e.g. [\"kalman\", \"systematic\"]");
        if (*m != "systematic" && *m != "kalman")
          s.fail("methods", "holds \"" + *m + "\", which is unknown; " + known);
        if (std::find(c.calibration_methods.begin(), c.calibration_methods.end(), *m) !=
            c.calibration_methods.end())
          s.fail("methods", "names \"" + *m + "\" twice; name each estimator once");
        c.calibration_methods.push_back(*m);
      }
      if (c.calibration_methods.empty())
        s.fail("methods",
               "is empty; name at least one estimator (\"systematic\" or \"kalman\") or "
               "remove it for the default, systematic");
    }
    const auto uses = [&](const char* m) {
      return std::find(c.calibration_methods.begin(), c.calibration_methods.end(), m) !=
             c.calibration_methods.end();
    };
    // The Kalman method estimates every term set; the slope method not the
    // lever arms and tGA.
    if (uses("systematic") &&
        (c.calibration_terms.has(TermGroup::lever) || c.calibration_terms.has(TermGroup::tGA)))
      s.fail("terms", "= \"" + terms +
                          "\": the end-of-run slope method cannot observe lever or tGA (they act "
                          "only while the table turns); use core, core+Ka2, core+gsens or "
                          "core+Ka2+gsens, or method = \"kalman\"");
  }
  {
    TomlSection s = section(root, "log", where);
    str(s, "level", c.log_level);
    s.finish();
    static const std::set<std::string> levels = {"trace", "debug", "info",
                                                 "warn",  "error", "critical"};
    if (!levels.count(c.log_level))
      s.fail("level", "= \"" + c.log_level +
                          "\" is unknown; use trace, debug, info, warn, error or critical");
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
