// rigd configuration: every key checked, messages name the key and the fix.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "rig/base/input_error.h"
#include "rig/daemon/config.h"

namespace rig::daemon {
namespace {

std::string error_of(const std::string& text) {
  try {
    parse_config(text, "rigd.toml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Config, EmptyFileGivesTheDefaults) {
  const Config c = parse_config("", "rigd.toml");
  EXPECT_EQ(c.turntable, "modbus-tcp:127.0.0.1:1502");
  EXPECT_EQ(c.imu, "socketcand:127.0.0.1:29536:can0");
  EXPECT_EQ(c.gpio, "none");
  EXPECT_DOUBLE_EQ(c.plan.align_s, 300.0);
  EXPECT_DOUBLE_EQ(c.plan.dwell_s, 300.0);
  EXPECT_NEAR(c.plan.rate_radps, kDeg, 1e-15);
  EXPECT_EQ(c.storage_dir, "/var/lib/rigd/runs");
  EXPECT_EQ(c.unix_socket, "/run/rigd/rigd.sock");
  EXPECT_TRUE(c.tcp.empty());
}

// The table's response timeout (Modbus answer, SCPI reply) is a setting:
// 0.25 s by default, read from [rig], checked against its range by name.
TEST(Config, TheTableResponseTimeoutIsASettingWithItsRange) {
  EXPECT_DOUBLE_EQ(parse_config("", "rigd.toml").table_response_timeout_s, 0.25);
  EXPECT_DOUBLE_EQ(parse_config("[rig]\ntable_response_timeout_s = 0.04\n", "rigd.toml")
                       .table_response_timeout_s,
                   0.04);
  const std::string e = error_of("[rig]\ntable_response_timeout_s = 0\n");
  EXPECT_NE(e.find("table_response_timeout_s"), std::string::npos) << e;
  EXPECT_NE(e.find("rigd.toml:2"), std::string::npos) << e;
}

TEST(Config, CalibrationTermsAreParsedAndCheckedForTheSlopeMethod) {
  EXPECT_TRUE(parse_config("", "rigd.toml").calibration_terms.is_core());
  EXPECT_EQ(
      parse_config("[calibration]\nterms = \"core+Ka2\"\n", "rigd.toml").calibration_terms.str(),
      "core+Ka2");
  std::string e = error_of("[calibration]\nterms = \"core+Ka3\"\n");
  EXPECT_NE(e.find("rigd.toml:2: [calibration] terms"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown term 'Ka3'"), std::string::npos) << e;
  e = error_of("[calibration]\nterms = \"core+lever\"\n");
  EXPECT_NE(e.find("cannot observe lever or tGA"), std::string::npos) << e;
  e = error_of("[calibration]\nterm = \"core\"\n");
  EXPECT_NE(e.find("term"), std::string::npos) << e;
}

// [calibration] method picks the end-of-run estimator, methods runs several
// (the first writes calibration.json); unknown, repeated, empty or doubly
// given ones are refused naming the key; lever and tGA are taken by the
// Kalman method alone, refused for the slope method with the reason.
TEST(Config, CalibrationMethodIsParsedAndChecked) {
  EXPECT_EQ(parse_config("", "rigd.toml").calibration_methods,
            std::vector<std::string>{"systematic"});
  const Config k =
      parse_config("[calibration]\nmethod = \"kalman\"\nterms = \"core+Ka2\"\n", "rigd.toml");
  EXPECT_EQ(k.calibration_methods, std::vector<std::string>{"kalman"});
  EXPECT_EQ(k.calibration_terms.str(), "core+Ka2");
  EXPECT_EQ(parse_config("[calibration]\nmethods = [\"kalman\", \"systematic\"]\n", "rigd.toml")
                .calibration_methods,
            (std::vector<std::string>{"kalman", "systematic"}));
  EXPECT_EQ(parse_config("[calibration]\nmethod = \"systematic\"\nterms = \"core+Ka2+gsens\"\n",
                         "rigd.toml")
                .calibration_methods,
            std::vector<std::string>{"systematic"});

  std::string e = error_of("[calibration]\nmethod = \"separated\"\n");
  EXPECT_NE(e.find("rigd.toml:2: [calibration] method = \"separated\" is unknown"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("\"kalman\""), std::string::npos) << e;
  e = error_of("[calibration]\nmethod = 3\n");
  EXPECT_NE(e.find("[calibration] method must be a string"), std::string::npos) << e;
  e = error_of("[calibration]\nmethods = [\"kalman\", \"slope\"]\n");
  EXPECT_NE(e.find("rigd.toml:2: [calibration] methods holds \"slope\""), std::string::npos) << e;
  e = error_of("[calibration]\nmethods = [\"kalman\", \"kalman\"]\n");
  EXPECT_NE(e.find("[calibration] methods names \"kalman\" twice"), std::string::npos) << e;
  e = error_of("[calibration]\nmethods = []\n");
  EXPECT_NE(e.find("[calibration] methods is empty"), std::string::npos) << e;
  e = error_of("[calibration]\nmethods = [1]\n");
  EXPECT_NE(e.find("[calibration] methods must hold strings"), std::string::npos) << e;
  e = error_of("[calibration]\nmethods = \"kalman\"\n");
  EXPECT_NE(e.find("[calibration] methods must be an array"), std::string::npos) << e;
  e = error_of("[calibration]\nmethod = \"kalman\"\nmethods = [\"kalman\"]\n");
  EXPECT_NE(e.find("rigd.toml:3: [calibration] methods is set together with method"),
            std::string::npos)
      << e;
  // The Kalman method takes every term set, the slope method not lever/tGA.
  for (const char* terms : {"core+lever", "core+tGA", "all"}) {
    const Config k =
        parse_config(std::string("[calibration]\nmethod = \"kalman\"\nterms = \"") + terms + "\"\n",
                     "rigd.toml");
    EXPECT_EQ(k.calibration_terms.str(), terms);
    e = error_of(std::string("[calibration]\nterms = \"") + terms + "\"\n");
    EXPECT_NE(e.find("slope method cannot observe lever or tGA"), std::string::npos) << e;
    EXPECT_NE(e.find("or method = \"kalman\""), std::string::npos) << e;
  }
  // With both methods the slope method refuses them.
  e = error_of("[calibration]\nmethods = [\"kalman\", \"systematic\"]\nterms = \"core+tGA\"\n");
  EXPECT_NE(e.find("slope method cannot observe lever or tGA"), std::string::npos) << e;
}

TEST(Config, TheShippedExampleIsValid) {
  const Config c = load_config(std::string(RIG_SOURCE_DIR) + "/systemd/rigd.toml");
  EXPECT_EQ(c.plan.name, "equal-interval");
  EXPECT_NEAR(c.site().latitude_rad, 45.0 * kDeg, 1e-15);
  EXPECT_DOUBLE_EQ(c.table_response_timeout_s, 0.25);
}

TEST(Config, KeysOfTheIssueAreRead) {
  const Config c = parse_config(R"(
[rig]
turntable = "modbus-tcp:10.0.0.5:502"
imu = "socketcan:can1"
gpio = "gpiochip0:estop=17,interlock=18"
[site]
latitude_deg = 30.5
height_m = 12.0
[plan]
name = "equal-interval"
align_s = 60
dwell_s = 90
rate_dps = 2.0
[storage]
dir = "/tmp/x"
[control]
unix = "/tmp/x.sock"
tcp = ""
token_file = ""
)",
                                "rigd.toml");
  EXPECT_EQ(c.turntable, "modbus-tcp:10.0.0.5:502");
  EXPECT_EQ(c.imu, "socketcan:can1");
  EXPECT_DOUBLE_EQ(c.plan.align_s, 60);
  EXPECT_DOUBLE_EQ(c.plan.dwell_s, 90);
  EXPECT_NEAR(c.plan.rate_radps, 2 * kDeg, 1e-15);
  EXPECT_NEAR(c.site().latitude_rad, 30.5 * kDeg, 1e-15);
}

TEST(Config, UnknownKeyIsNamedWithTheKnownOnes) {
  const std::string e = error_of("[plan]\nalign_s = 10\nalighn_s = 5\n");
  EXPECT_NE(e.find("rigd.toml:3"), std::string::npos) << e;
  EXPECT_NE(e.find("[plan] alighn_s is not a known key"), std::string::npos) << e;
  EXPECT_NE(e.find("align_s"), std::string::npos) << e;
}

TEST(Config, UnknownSectionIsNamed) {
  const std::string e = error_of("[plans]\nalign_s = 10\n");
  EXPECT_NE(e.find("\"plans\" is not a rigd section"), std::string::npos) << e;
}

TEST(Config, BadValuesNameTheKeyAndTheRange) {
  EXPECT_NE(error_of("[plan]\ndwell_s = -5\n").find("[plan] dwell_s = -5 is out of range"),
            std::string::npos);
  EXPECT_NE(error_of("[plan]\ndwell_s = \"long\"\n").find("[plan] dwell_s must be a number"),
            std::string::npos);
  EXPECT_NE(error_of("[site]\nlatitude_deg = 95\n").find("[site] latitude_deg"), std::string::npos);
  EXPECT_NE(error_of("[log]\nlevel = \"loud\"\n").find("[log] level"), std::string::npos);
  EXPECT_NE(error_of("[plan]\nname = \"nope.toml\"\n").find("[plan] name"), std::string::npos);
  EXPECT_NE(error_of("[storage]\ndir = 5\n").find("[storage] dir must be a string"),
            std::string::npos);
}

TEST(Config, BadTransportStringsAreNamed) {
  const std::string e = error_of("[rig]\nturntable = \"modbus:1.2.3.4\"\n");
  EXPECT_NE(e.find("[rig] turntable"), std::string::npos) << e;
  EXPECT_NE(error_of("[rig]\nimu = \"can0\"\n").find("[rig] imu"), std::string::npos);
  EXPECT_NE(error_of("[rig]\ngpio = \"gpio17\"\n").find("[rig] gpio"), std::string::npos);
}

// GIVEN the table-rate and GPIO keys WHEN read THEN good values land,
// bad ones name the key and the range (rig-run/1 asks >= 10 Hz)
TEST(Config, TableRateAndSimGpioAreChecked) {
  const Config c =
      parse_config("[rig]\ntable_rate_hz = 50\ngpio = \"sim:127.0.0.1:1503\"\n", "t.toml");
  EXPECT_DOUBLE_EQ(c.table_rate_hz, 50.0);
  EXPECT_EQ(c.gpio, "sim:127.0.0.1:1503");
  EXPECT_DOUBLE_EQ(parse_config("", "t.toml").table_rate_hz, 20.0);
  EXPECT_NE(error_of("[rig]\ntable_rate_hz = 5\n").find("[rig] table_rate_hz = 5 is out of range"),
            std::string::npos)
      << error_of("[rig]\ntable_rate_hz = 5\n");
  EXPECT_NE(error_of("[rig]\ngpio = \"sim:localhost\"\n").find("sim needs HOST:PORT"),
            std::string::npos)
      << error_of("[rig]\ngpio = \"sim:localhost\"\n");
}

TEST(Config, TcpNeedsAReadableToken) {
  EXPECT_NE(error_of("[control]\ntcp = \"127.0.0.1:7700\"\n").find("[control] token_file"),
            std::string::npos);
  EXPECT_NE(error_of("[control]\ntcp = \"127.0.0.1\"\ntoken_file = \"/etc/hostname\"\n")
                .find("[control] tcp"),
            std::string::npos);
  EXPECT_NE(error_of("[control]\ntcp = \"127.0.0.1:7700\"\ntoken_file = \"/nonexistent\"\n")
                .find("cannot be read"),
            std::string::npos);
}

// GIVEN [plan] dir and name
// WHEN read
// THEN a relative dir is taken from the config file's directory (default
//      "plans": /etc/rigd/plans), the plan is found by name in it, and a
//      name that is a path is refused naming [plan] name
TEST(Config, PlansComeFromThePlanDirectoryByName) {
  namespace fs = std::filesystem;
  EXPECT_EQ(parse_config("", "/etc/rigd/rigd.toml").plan_dir, fs::path("/etc/rigd/plans"));
  EXPECT_EQ(parse_config("[plan]\ndir = \"/srv/plans\"\n", "/etc/rigd/rigd.toml").plan_dir,
            fs::path("/srv/plans"));
  const fs::path d = fs::temp_directory_path() / ("rigd-cfg-plans-" + std::to_string(::getpid()));
  fs::create_directories(d);
  std::ofstream(d / "p.toml") << "[[position]]\n  [[position.rotation]]\n  angle_deg = 90\n";
  const Config c =
      parse_config("[plan]\ndir = \"" + d.string() + "\"\nname = \"p\"\n", "rigd.toml");
  EXPECT_EQ(c.plan.name, "p");
  const std::string e = error_of("[plan]\ndir = \"" + d.string() + "\"\nname = \"" +
                                 (d / "p.toml").string() + "\"\n");
  EXPECT_NE(e.find("[plan] name"), std::string::npos) << e;
  EXPECT_NE(e.find("not a file name"), std::string::npos) << e;
  EXPECT_NE(error_of("[plan]\ndir = \"\"\n").find("[plan] dir"), std::string::npos);
  fs::remove_all(d);
}

// GIVEN an integer no double holds exactly
// WHEN read for a number key
// THEN an InputError naming the key (not a library exception)
TEST(Config, AnUnrepresentableIntegerNamesTheKey) {
  const std::string e = error_of("[plan]\ndwell_s = 9007199254740993\n");
  EXPECT_NE(e.find("[plan] dwell_s"), std::string::npos) << e;
}

// GIVEN the control keys of the TCP listener
// WHEN read
// THEN insecure and idle_timeout_s land; TLS keys without tcp are named
TEST(Config, ControlListenerKeys) {
  EXPECT_DOUBLE_EQ(parse_config("", "t.toml").idle_timeout_s, 300.0);
  EXPECT_FALSE(parse_config("", "t.toml").insecure);
  EXPECT_DOUBLE_EQ(parse_config("[control]\nidle_timeout_s = 5\n", "t.toml").idle_timeout_s, 5.0);
  EXPECT_NE(error_of("[control]\ninsecure = true\n").find("[control] insecure"), std::string::npos);
  EXPECT_NE(error_of("[control]\ninsecure = 1\n").find("must be true or false"), std::string::npos);
  EXPECT_NE(error_of("[control]\ntls_cert = \"/x.pem\"\n").find("[control] tls_cert"),
            std::string::npos);
}

TEST(Config, SyntaxErrorsGiveTheLine) {
  const std::string e = error_of("[rig]\nturntable = \n");
  EXPECT_NE(e.find("rigd.toml:2"), std::string::npos) << e;
}

// GIVEN [control] tcp with an IPv6 address without brackets (the old
// parser took "::1" as the host)
// WHEN read
// THEN it is refused, naming the key and the bracketed form
TEST(Config, TcpIpv6NeedsBrackets) {
  const std::string e = error_of("[control]\ntcp = \"::1:7700\"\ninsecure = true\n");
  EXPECT_NE(e.find("rigd.toml:2: [control] tcp is invalid"), std::string::npos) << e;
  EXPECT_NE(e.find("[::1]:7700"), std::string::npos) << e;
}

}  // namespace
}  // namespace rig::daemon

namespace rig::daemon {
namespace {

// GIVEN a configuration of an older rigd with [rig] connect_timeout_s
// WHEN it is read
// THEN it is accepted (no exit 2 after an upgrade) with a warning naming
//      the file and the key as unused, and the shipped example has no such key
TEST(Config, ConnectTimeoutOfOlderFilesIsAcceptedWithAWarning) {
  const Config c = parse_config("[rig]\nconnect_timeout_s = 10.0\n", "old.toml");
  ASSERT_EQ(c.warnings.size(), 1u);
  EXPECT_NE(c.warnings[0].find("old.toml: [rig] connect_timeout_s is no longer used"),
            std::string::npos)
      << c.warnings[0];
  EXPECT_TRUE(parse_config("[rig]\nimu_rate_hz = 100\n", "new.toml").warnings.empty());
  EXPECT_TRUE(load_config(std::string(RIG_SOURCE_DIR) + "/systemd/rigd.toml").warnings.empty());
  EXPECT_NE(error_of("[rig]\nconnect_timeout_s = -1\n").find("connect_timeout_s"),
            std::string::npos);
}

// GIVEN no configuration file
// WHEN rigd reads it
// THEN the message names the file and the installed example to copy
//      (before: "example: systemd/rigd.toml", a path of the source tree)
TEST(Config, AMissingFilePointsAtTheInstalledExample) {
  std::string msg;
  try {
    load_config("/nonexistent/rigd.toml");
  } catch (const InputError& e) {
    msg = e.what();
  }
  EXPECT_NE(msg.find("/nonexistent/rigd.toml: cannot read the configuration"), std::string::npos)
      << msg;
  EXPECT_NE(msg.find("/etc/rigd/rigd.toml.example"), std::string::npos) << msg;
  EXPECT_EQ(msg.find("systemd/rigd.toml"), std::string::npos) << msg;
}

// The IMU map keys (issue 16): files next to the config, checked at start-up.
class ImuMapConfig : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("rigd-imu-map-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
    const std::string data = RIG_SOURCE_DIR "/tests/data/dbc/";
    for (const char* f :
         {"acme-motorola.dbc", "acme-motorola-map.toml", "ximu-fd.dbc", "ximu-fd-map.toml"})
      std::filesystem::copy_file(data + f, dir_ / f,
                                 std::filesystem::copy_options::overwrite_existing);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string config_error(const std::string& text) {
    try {
      parse_config(text, (dir_ / "rigd.toml").string());
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  void write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
  }
  std::string slurp(const std::string& name) {
    std::ifstream in(dir_ / name);
    return {std::istreambuf_iterator<char>(in), {}};
  }
  std::filesystem::path dir_;
};

TEST_F(ImuMapConfig, DbcAndMapAreReadRelativeToTheConfigAndCaptureIsRead) {
  const Config c = parse_config(
      "[rig]\nimu_dbc = \"acme-motorola.dbc\"\nimu_map = \"acme-motorola-map.toml\"\n"
      "[storage]\ncapture = true\n",
      (dir_ / "rigd.toml").string());
  EXPECT_EQ(c.imu_dbc, dir_ / "acme-motorola.dbc");
  EXPECT_EQ(c.imu_map, dir_ / "acme-motorola-map.toml");
  EXPECT_TRUE(c.capture);
  EXPECT_FALSE(parse_config("", "rigd.toml").capture);
  EXPECT_TRUE(parse_config("", "rigd.toml").imu_map.empty());
}

TEST_F(ImuMapConfig, BadMapsAndDbcsAreOneLineNamingFileAndLineOrSignal) {
  const std::string keys = "[rig]\nimu_dbc = \"acme-motorola.dbc\"\nimu_map = \"m.toml\"\n";
  // A map without its DBC, and the other way round.
  EXPECT_NE(config_error("[rig]\nimu_map = \"acme-motorola-map.toml\"\n").find("imu_map"),
            std::string::npos);
  EXPECT_NE(config_error("[rig]\nimu_dbc = \"acme-motorola.dbc\"\n").find("imu_dbc"),
            std::string::npos);
  // A mapped signal the DBC lacks.
  std::string map = slurp("acme-motorola-map.toml");
  std::string bad = map;
  bad.replace(bad.find("ACME_GYRO.rate_x"), 16, "ACME_GYRO.rate_w");
  write("m.toml", bad);
  std::string e = config_error(keys);
  EXPECT_NE(e.find("m.toml:"), std::string::npos) << e;
  EXPECT_NE(e.find("rate_w"), std::string::npos) << e;
  EXPECT_NE(e.find("rate_x"), std::string::npos) << e;  // the ones it has
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  // A signal too narrow for the range the map asks (16-bit at 0.01 deg/s: +-327 deg/s).
  bad = map;
  bad.replace(bad.find("range = 300"), 11, "range = 400");
  write("m.toml", bad);
  e = config_error(keys);
  EXPECT_NE(e.find("m.toml:"), std::string::npos) << e;
  EXPECT_NE(e.find("reaches only"), std::string::npos) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  // A layout of 64-byte CAN FD frames: taken (every IMU link carries CAN FD).
  EXPECT_EQ(config_error("[rig]\nimu_dbc = \"ximu-fd.dbc\"\nimu_map = \"ximu-fd-map.toml\"\n"), "");
  // An FD message of 60 bytes, a length no CAN FD frame has: the DBC line and message.
  std::string dbc = slurp("ximu-fd.dbc");
  dbc.replace(dbc.find("XIMU_FD: 64"), 11, "XIMU_FD: 60");
  write("x.dbc", dbc);
  e = config_error("[rig]\nimu_dbc = \"x.dbc\"\nimu_map = \"ximu-fd-map.toml\"\n");
  EXPECT_NE(e.find("x.dbc:"), std::string::npos) << e;
  EXPECT_NE(e.find("XIMU_FD"), std::string::npos) << e;
  EXPECT_NE(e.find("DLC 60"), std::string::npos) << e;
  EXPECT_NE(e.find("no CAN FD frame"), std::string::npos) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  // A missing file.
  e = config_error("[rig]\nimu_dbc = \"nope.dbc\"\nimu_map = \"acme-motorola-map.toml\"\n");
  EXPECT_NE(e.find("nope.dbc"), std::string::npos) << e;
}

}  // namespace
}  // namespace rig::daemon
