// rigd's configuration: a TOML file (the commented example is systemd/rigd.toml,
// installed as /etc/rigd/rigd.toml.example). Every key is checked: an unknown key
// or a bad value throws rig::InputError naming the file, the key and the fix
// (rigd exits 2).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "rig/base/earth.h"
#include "rig/base/term_set.h"
#include "rig/base/units.h"
#include "rig/proto/plan.h"
#include "rig/records/acceptance.h"

namespace rig::daemon {

inline constexpr const char* kDefaultConfigPath = "/etc/rigd/rigd.toml";
/// Where the package (and `cmake --install`) puts the commented example.
inline constexpr const char* kExampleConfigPath = "/etc/rigd/rigd.toml.example";

/// How the plan is run; SI inside.
struct PlanConfig {
  std::string name = "equal-interval";  ///< "equal-interval" or a plan's name in Config::plan_dir
  double align_s = 300.0;               ///< static alignment after each position move (s)
  double dwell_s = 300.0;               ///< static dwell after each rotation (s)
  double rate_radps = 1.0 * kDeg;       ///< rotation cruise rate (rad/s)
  double accel_radps2 = 5.0 * kDeg;     ///< rotation acceleration (rad/s^2)
  double move_rate_radps = 5.0 * kDeg;  ///< position moves between rotations (rad/s)
  double settle_s = 1.0;                ///< at rest after in-position before a window opens (s)
  /// The defaults a plan runs with (rig::timed_plan): the plan file's own
  /// values win over these.
  PlanTiming timing() const { return {align_s, dwell_s, rate_radps, accel_radps2, settle_s}; }
};

struct Config {
  std::filesystem::path file;  ///< where it was read from ("" = defaults)
  // [rig]
  std::string turntable = "modbus-tcp:127.0.0.1:1502";
  std::string imu = "socketcand:127.0.0.1:29536:can0";
  std::string gpio = "none";
  /// The IMU's DBC file and IMU map (proto/imu-can.md, rig-imu-map/1);
  /// both empty = the built-in rig-imu-can/1 decoder. Relative paths are
  /// to the config file's directory.
  std::filesystem::path imu_dbc, imu_map;
  double imu_rate_hz = 200.0;   ///< nominal IMU sample rate (Hz)
  double imu_timeout_s = 0.5;   ///< no sample for this long (wall s) = dropout
  double table_poll_s = 0.02;   ///< slowest turntable state poll period (wall s)
  double table_rate_hz = 20.0;  ///< table.csv rows per sensor second to aim for (Hz, >= 10)
  double table_response_timeout_s = 0.25;  ///< Modbus answer / SCPI reply within (wall s)
  double preflight_s = 2.0;                ///< IMU stream checked over this much sensor time (s)
  // [site]
  double latitude_deg = 45.0;
  double height_m = 0.0;
  double gravity_mps2 = 0.0;    ///< local gravity (m/s^2); 0 = WGS-84 normal gravity
  double earth_rate_dph = 0.0;  ///< Earth rate (deg/h); 0 = WGS-84 (7.2921151467e-5 rad/s)
  double base_azimuth_deg = 0.0;
  // [plan]
  PlanConfig plan;
  /// Where plan files are ([plan] dir; relative = to the config file's
  /// directory; default "plans", i.e. /etc/rigd/plans). rigd_main reads
  /// plans only from here, by name (plan_store.h).
  std::filesystem::path plan_dir = "plans";
  // [storage]
  std::filesystem::path storage_dir = "/var/lib/rigd/runs";
  bool capture = false;  ///< [storage] capture: bus.log (raw IMU frames) in each run
  // [control]
  std::string unix_socket = "/run/rigd/rigd.sock";
  std::string tcp;  ///< "HOST:PORT"; "" = off
  std::filesystem::path token_file;
  std::string token;                        ///< read from token_file when tcp is on
  std::filesystem::path tls_cert, tls_key;  ///< PEM; TCP is TLS when set
  bool insecure = false;                    ///< plain TCP allowed (no TLS)
  double idle_timeout_s = 300.0;  ///< a session with no request and no line sent is closed
  // [records]
  std::string records_url;  ///< the records database; "" = records.db in storage_dir
  // [acceptance]
  records::AcceptanceLimits acceptance;  ///< limits for every unit (empty: none)
  /// Per-model limits: DIR/MODEL.toml (an [acceptance] table) for a run
  /// whose unit model has one ("" = none; relative = to the config file).
  std::filesystem::path acceptance_dir;
  // [http] the read-only page (http_server.h); off unless listen is set
  std::string http_listen;          ///< "HOST:PORT"; "" = off
  bool http_public = false;         ///< a listen address other than loopback allowed
  double http_sessions = 16;        ///< open connections at most
  double http_idle_timeout_s = 10;  ///< a connection's whole request within this
  // [calibration]
  /// The estimators of the end-of-run solve ([calibration] method = "systematic"
  /// | "kalman", or methods = [...] for more than one): the first writes
  /// calibration.json, the others go beside it (run_solve.h).
  std::vector<std::string> calibration_methods = {"systematic"};
  /// The terms they estimate ([calibration] terms, e.g. "core+Ka2"); lever
  /// and tGA only with the Kalman method alone (the slope method cannot
  /// observe them).
  TermSet calibration_terms;
  // [log]
  std::string log_level = "info";
  /// Settings accepted from older files that no longer do anything, one
  /// line each naming the file and the key (rigd logs them as warnings).
  std::vector<std::string> warnings;

  Site site() const;
};

/// Reads and checks `file`. Throws InputError("FILE: [table] key ...: fix").
Config load_config(const std::filesystem::path& file);
/// Same from text; `where` names the source in messages.
Config parse_config(const std::string& text, const std::string& where);

}  // namespace rig::daemon
