#include <gtest/gtest.h>

#include "rig/proto/run_format.h"
#include "synthetic_run.h"
#include "test_util.h"

using namespace rig;
namespace fs = std::filesystem;

namespace {

fs::path write_small_run(const std::string& name) {
  test::SyntheticConfig cfg;
  cfg.align_s = cfg.dwell_s = 10;
  test::SyntheticPosition p;
  p.C_bn = Mat3::Identity();
  p.rotations.push_back({Vec3::UnitX(), kPi / 2});
  const rig::Run run = test::make_synthetic_run(cfg, {p});
  const fs::path dir = test::temp_dir(name);
  test::write_run(run, dir);
  return dir;
}

std::string read_error(const fs::path& dir) {
  return test::input_error_of([&] { read_run(dir); });
}

}  // namespace

TEST(RunFormat, WriteThenReadRoundTripsExactly) {
  test::SyntheticConfig cfg;
  cfg.align_s = cfg.dwell_s = 10;
  cfg.accel_noise_1s = 1e-4;
  test::SyntheticPosition p;
  p.C_bn = Rz(0.1);
  p.rotations.push_back({Vec3::UnitY(), 0.3});
  const rig::Run run = test::make_synthetic_run(cfg, {p});
  const fs::path dir = test::temp_dir("roundtrip");
  {
    RunWriter w(dir, run.info);
    for (const auto& s : run.imu) w.append_imu(s);
    for (const auto& t : run.table) w.append_table(t.t_s, t.angle_rad);
    for (const auto& s : run.steps) w.append_step(s);
  }
  const rig::Run back = read_run(dir);
  ASSERT_EQ(back.imu.size(), run.imu.size());
  for (size_t i = 0; i < run.imu.size(); ++i) {
    EXPECT_EQ(back.imu[i].t_s, run.imu[i].t_s);
    EXPECT_EQ(back.imu[i].dtheta_b, run.imu[i].dtheta_b);
    EXPECT_EQ(back.imu[i].dv_b, run.imu[i].dv_b);
  }
  EXPECT_EQ(back.steps.size(), 1u);
  EXPECT_EQ(back.steps[0].dwell_end_s, run.steps[0].dwell_end_s);
  EXPECT_DOUBLE_EQ(back.info.site.gravity_mps2, run.info.site.gravity_mps2);
}

TEST(RunFormat, MissingGravityUsesWgs84AndStandardEarthRate) {
  const fs::path dir = write_small_run("wgs84");
  test::write_text(dir / "run.json",
                   R"({"format":"rig-run/1","site":{"latitude_deg":-33.9,"height_m":0.0},)"
                   R"("turntable":{"geometry":"horizontal","base_azimuth_deg":0.0},)"
                   R"("imu":{"rate_hz":50.0},"unknown_key":1})");
  const rig::Run r = read_run(dir);
  EXPECT_FALSE(r.info.gravity_given);
  EXPECT_NEAR(r.info.site.gravity_mps2, 9.79641, 1e-5);  // WGS-84 normal gravity at 33.9 deg
  EXPECT_EQ(r.info.site.earth_rate_radps, 7.2921151467e-5);
}

TEST(RunFormat, WrappedTableAnglesAreUnwrapped) {
  std::vector<TableSample> t;
  for (int i = 0; i < 50; ++i)
    t.push_back({i * 0.1, Vec3(std::fmod(350.0 + i, 360.0), 10, 359.0 - i) * kDeg});
  unwrap_table_angles(t);
  for (int i = 0; i < 50; ++i) {
    EXPECT_NEAR(t[i].angle_rad[0], (350.0 + i) * kDeg, 1e-12);
    EXPECT_NEAR(t[i].angle_rad[2], (359.0 - i) * kDeg, 1e-12);
  }
}

// A run.json with the site keys and rate given.
#define RUN_JSON(site, rate)                                                             \
  R"({"format":"rig-run/1","site":{)" site R"(},"turntable":{"geometry":"horizontal"},)" \
  R"("imu":{"rate_hz":)" rate "}}"

struct BadInput {
  const char* name;
  const char* file;
  int line;
  const char* content;
  const char* expect;  // substring of the message
};

class RunFormatBadInput : public ::testing::TestWithParam<BadInput> {};

TEST_P(RunFormatBadInput, NamesFileLineAndField) {
  const BadInput& c = GetParam();
  const fs::path dir = write_small_run(std::string("bad-") + c.name);
  if (c.line == 0)
    test::write_text(dir / c.file, c.content);  // the whole file
  else
    test::replace_line(dir / c.file, c.line, c.content);
  const std::string msg = read_error(dir);
  EXPECT_NE(msg.find(c.expect), std::string::npos) << "message: " << msg;
}

INSTANTIATE_TEST_SUITE_P(
    Cases, RunFormatBadInput,
    ::testing::Values(
        BadInput{"number", "imu.csv", 5, "0.1,abc,0,0,0,0,0.0",
                 "imu.csv:5: column 2 (dtheta_x_rad)"},
        BadInput{"missing", "imu.csv", 6, "0.12,0,0,0,0,0", "imu.csv:6: 6 columns, expected 7"},
        BadInput{"extra", "imu.csv", 7, "0.14,0,0,0,0,0,0,0", "imu.csv:7: more than 7 columns"},
        BadInput{"nan", "imu.csv", 8, "0.16,nan,0,0,0,0,0", "imu.csv:8: column 2"},
        BadInput{"inf", "imu.csv", 9, "0.18,0,0,inf,0,0,0", "imu.csv:9: column 4"},
        BadInput{"time", "imu.csv", 10, "0.01,0,0,0,0,0,9.8", "imu.csv:10: t_s"},
        BadInput{"header", "imu.csv", 1, "t,a,b,c", "imu.csv:1: header"},
        BadInput{"table", "table.csv", 2, "x,0,0,0", "table.csv:2: column 1 (t_s)"},
        BadInput{"steps", "steps.csv", 2, "1,0,5,4,9", "steps.csv:2: times must satisfy"},
        BadInput{"outside", "steps.csv", 2, "1,0,10,25,99999", "outside the IMU data"},
        BadInput{
            "version", "run.json", 0,
            R"({"format":"rig-run/2","site":{"latitude_deg":1},"turntable":{"geometry":"horizontal"},"imu":{"rate_hz":50}})",
            "\"rig-run/2\" is not supported"},
        BadInput{"json", "run.json", 0, "{not json", "not valid JSON"},
        BadInput{
            "geometry", "run.json", 0,
            R"({"format":"rig-run/1","site":{"latitude_deg":1},"turntable":{"geometry":"diagonal"},"imu":{"rate_hz":50}})",
            "turntable.geometry \"diagonal\" unknown"},
        // Non-physical site values, named with the key and the range.
        BadInput{"gravity", "run.json", 0,
                 RUN_JSON(R"("latitude_deg":45,"gravity_mps2":1e300)", "50"),
                 "site.gravity_mps2 = 1e+300 is outside [9.7, 9.9] m/s^2"},
        BadInput{"gravity_zero", "run.json", 0,
                 RUN_JSON(R"("latitude_deg":45,"gravity_mps2":0.98)", "50"),
                 "site.gravity_mps2 = 0.98 is outside"},
        BadInput{"latitude", "run.json", 0, RUN_JSON(R"("latitude_deg":95)", "50"),
                 "site.latitude_deg = 95 is outside [-90, 90] deg"},
        BadInput{"latitude_overflow", "run.json", 0, RUN_JSON(R"("latitude_deg":1e400)", "50"),
                 "run.json: not valid JSON (number overflow parsing '1e400')"},
        BadInput{"latitude_string", "run.json", 0, RUN_JSON(R"("latitude_deg":"45N")", "50"),
                 "site: \"latitude_deg\" must be a finite number"},
        BadInput{"height", "run.json", 0, RUN_JSON(R"("latitude_deg":45,"height_m":1e6)", "50"),
                 "site.height_m = 1000000 is outside [-11000, 9000] m"},
        BadInput{"earth_rate", "run.json", 0,
                 RUN_JSON(R"("latitude_deg":45,"earth_rate_dph":1504.107)", "50"),
                 "site.earth_rate_dph = 1504.107 is outside [15, 15.1] deg/h"},
        BadInput{"rate_zero", "run.json", 0, RUN_JSON(R"("latitude_deg":45)", "0"),
                 "imu.rate_hz = 0 is outside [1, 100000] Hz"},
        BadInput{"rate_negative", "run.json", 0, RUN_JSON(R"("latitude_deg":45)", "-50"),
                 "imu.rate_hz = -50 is outside"},
        // imu.csv timing against rate_hz (50 Hz: rows 0.02 s apart).
        BadInput{"gap", "imu.csv", 30, "0.6,0,0,0,0,0,0.196",
                 "imu.csv:30: t_s 0.6 is 0.04 s after"},
        BadInput{"jump", "imu.csv", 40, "1.28,0,0,0,0,0,0.196",
                 "imu.csv:40: t_s 1.28 is 0.52 s after the previous row, 26 sample periods"},
        BadInput{"rate", "run.json", 0, RUN_JSON(R"("latitude_deg":45)", "49"), "imu.csv:2-"},
        // steps.csv windows
        BadInput{"steps_overlap", "steps.csv", 0,
                 "step,align_start_s,rotate_start_s,rotate_end_s,dwell_end_s\n"
                 "1,0,10,100,110\n2,50,105,106,109\n",
                 "steps.csv:3: step 2 overlaps step 1"}),
    [](const auto& info) { return std::string(info.param.name); });

TEST(RunFormat, MissingFileIsNamed) {
  const fs::path dir = write_small_run("nofile");
  fs::remove(dir / "table.csv");
  EXPECT_NE(read_error(dir).find("table.csv: cannot open"), std::string::npos) << read_error(dir);
}

TEST(RunFormat, CalibrationRoundTripAndMissingParameter) {
  const fs::path dir = test::temp_dir("calfile");
  Calibration c;
  c.method = "systematic";
  c.parameters = test::paper_errors();
  c.sigma.setConstant(1e-7);
  write_calibration(dir / "c.json", c, R"({"iterations": 4})");
  const Calibration back = read_calibration(dir / "c.json");
  EXPECT_EQ(back.parameters.k, c.parameters.k);
  EXPECT_EQ(back.sigma, c.sigma);
  EXPECT_EQ(back.method, "systematic");
  std::string text = test::read_text(dir / "c.json");
  text.replace(text.find("\"Mgzy\""), 6, "\"Mgzq\"");
  test::write_text(dir / "c.json", text);
  try {
    read_calibration(dir / "c.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("Mgzy"), std::string::npos) << e.what();
  }
}

// The tool turns bad input into one line and exit code 2, and never crashes.
TEST(Rigcal, BadInputExitsWithCode2) {
  const fs::path dir = write_small_run("rigcal-bad");
  test::replace_line(dir / "imu.csv", 12, "0.2,0,0,zzz,0,0,0");
  const auto r = test::run_command(std::string(RIG_BIN_DIR) + "/rigcal solve " + dir.string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("imu.csv:12: column 4"), std::string::npos) << r.output;
  const auto missing =
      test::run_command(std::string(RIG_BIN_DIR) + "/rigcal solve /nonexistent/run");
  EXPECT_EQ(missing.exit_code, 2) << missing.output;
}

// GIVEN a writer with temperature.csv opened
// WHEN temperatures are appended and the file is read back
// THEN the rows come back exactly; a writer without it writes no file
TEST(RunFormat, TemperatureCsvRoundTripsAndIsOptional) {
  const fs::path dir = write_small_run("temperature");
  {
    RunInfo info;
    RunWriter w(dir / "with", info);
    w.open_temperature();
    w.append_temperature(1.0, 25.0);
    w.append_temperature(2.005, 25.125);
  }
  const auto t = read_temperature_csv(dir / "with" / "temperature.csv");
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[1].t_s, 2.005);
  EXPECT_EQ(t[1].temp_c, 25.125);
  {
    RunInfo info;
    RunWriter w(dir / "without", info);
    w.append_temperature(1.0, 25.0);  // not opened: ignored
  }
  EXPECT_FALSE(fs::exists(dir / "without" / "temperature.csv"));
  test::write_text(dir / "header_only.csv", "t_s,temp_c\n");
  EXPECT_TRUE(read_temperature_csv(dir / "header_only.csv").empty());
}

// GIVEN samples with status bits fed to ImuStatusRunner and a RunWriter
// WHEN the rows are written and read back
// THEN each run of equal non-zero bits is one row (first and last t_s, the
//      bits, the count), zero bits end a run and write nothing, and the
//      rows come back exactly with their line numbers
TEST(RunFormat, ImuStatusRowsGroupRunsOfEqualFlagsAndRoundTrip) {
  const fs::path dir = test::temp_dir("imu-status");
  const unsigned bits[] = {0, 64, 64, 64, 0, 0, 4, 5, 5, 0, 1};
  std::vector<ImuStatusRun> rows;
  {
    RunInfo info;
    RunWriter w(dir, info);
    w.open_imu_status();
    ImuStatusRunner runner;
    ImuStatusRun done;
    for (size_t i = 0; i < std::size(bits); ++i)
      if (runner.add(0.005 * static_cast<double>(i + 1), bits[i], done)) {
        w.append_imu_status(done);
        rows.push_back(done);
      }
    ASSERT_TRUE(runner.finish(done));  // the fault at the end is still open
    w.append_imu_status(done);
    rows.push_back(done);
    EXPECT_FALSE(runner.finish(done));
  }
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(test::read_text(dir / "imu_status.csv"),
            "start_s,end_s,status,samples\n0.01,0.02,64,3\n0.035,0.035,4,1\n0.04,0.045,5,2\n"
            "0.055,0.055,1,1\n");
  const auto back = read_imu_status_csv(dir / "imu_status.csv");
  ASSERT_EQ(back.size(), rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(back[i].start_s, rows[i].start_s);
    EXPECT_EQ(back[i].end_s, rows[i].end_s);
    EXPECT_EQ(back[i].status, rows[i].status);
    EXPECT_EQ(back[i].samples, rows[i].samples);
    EXPECT_EQ(back[i].line, i + 2);
  }
  EXPECT_TRUE(read_imu_status_csv(dir / "absent.csv").empty());
  {
    RunInfo info;
    RunWriter w(dir / "without", info);
    w.append_imu_status(rows[0]);  // not opened: ignored
  }
  EXPECT_FALSE(fs::exists(dir / "without" / "imu_status.csv"));
}

// GIVEN imu_status.csv rows that break its rules
// THEN the reader names the line, the column and the fix
TEST(RunFormat, BadImuStatusRowsAreNamed) {
  const fs::path dir = test::temp_dir("imu-status-bad");
  auto err = [&](const std::string& rows) {
    test::write_text(dir / "imu_status.csv", "start_s,end_s,status,samples\n" + rows);
    return test::input_error_of([&] { read_imu_status_csv(dir / "imu_status.csv"); });
  };
  EXPECT_NE(err("2,1,1,2\n").find("imu_status.csv:2: start_s 2 is after end_s 1"),
            std::string::npos);
  EXPECT_NE(err("1,2,1,2\n2,3,1,2\n").find("imu_status.csv:3: start_s 2 is not after"),
            std::string::npos);
  EXPECT_NE(err("1,2,0,2\n").find("imu_status.csv:2: status 0 is not an integer in 1..255"),
            std::string::npos);
  EXPECT_NE(err("1,2,256,2\n").find("status 256"), std::string::npos);
  EXPECT_NE(err("1,2,1.5,2\n").find("status 1.5"), std::string::npos);
  EXPECT_NE(err("1,2,1,0\n").find("imu_status.csv:2: samples 0 is not a positive integer"),
            std::string::npos);
  EXPECT_NE(err("1,2,1,1\n").find("one sample has start_s = end_s"), std::string::npos);
  EXPECT_NE(err("1,1,1,3\n").find("one sample has start_s = end_s"), std::string::npos);
  EXPECT_NE(err("1,2,1\n").find("imu_status.csv:2: 3 columns, expected 4 (samples is missing)"),
            std::string::npos);
  test::write_text(dir / "imu_status.csv", "t_s,status\n");
  EXPECT_NE(test::input_error_of([&] {
              read_imu_status_csv(dir / "imu_status.csv");
            }).find("imu_status.csv:1: header"),
            std::string::npos);
}

// GIVEN temperature.csv rows that are not temperatures in degC at increasing times
// THEN the reader names the line and the column
TEST(RunFormat, BadTemperatureRowsAreNamed) {
  const fs::path dir = test::temp_dir("temperature-bad");
  auto err = [&](const std::string& text) {
    test::write_text(dir / "temperature.csv", text);
    return test::input_error_of([&] { read_temperature_csv(dir / "temperature.csv"); });
  };
  EXPECT_NE(err("t_s,temp_c\n1,25\n1,25\n").find("temperature.csv:3: t_s 1 does not increase"),
            std::string::npos);
  EXPECT_NE(err("t_s,temp_c\n1,298.15\n").find("temperature.csv:2: temp_c 298.15 is outside"),
            std::string::npos);
  EXPECT_NE(err("t_s,temp_c\n1,nan\n").find("temperature.csv:2: column 2 (temp_c)"),
            std::string::npos);
  EXPECT_NE(err("t_s,temp_K\n").find("temperature.csv:1: header"), std::string::npos);
}

// GIVEN a run with a plan's static window after its last step: 400 s of
//       data, more than twice its one step (10 s align, a 90 s turn, 10 s dwell)
// WHEN read with and without static.csv
// THEN without it the run is refused as missing steps.csv rows (as before);
//      with it read_run holds the window exactly and accepts the run
TEST(RunFormat, StaticCsvRoundTripsAndIsOptional) {
  const fs::path dir = write_small_run("static");
  EXPECT_TRUE(read_run(dir).static_windows.empty());
  rig::Run run = read_run(dir);
  const double step_end = run.steps.back().dwell_end_s;
  const double dt = 1.0 / run.info.imu_rate_hz;
  const ImuSample still = run.imu.back();
  for (int k = 1; k <= 400 * 50; ++k) {
    ImuSample s = still;
    s.t_s = still.t_s + k * dt;
    run.imu.push_back(s);
  }
  const double t_end = run.imu.back().t_s;
  auto write = [&](const fs::path& to, bool with_static) {
    RunWriter w(to, run.info);
    for (const auto& s : run.imu) w.append_imu(s);
    for (const auto& t : run.table) w.append_table(t.t_s, t.angle_rad);
    for (const auto& s : run.steps) w.append_step(s);
    if (with_static) w.append_static(StaticWindow{step_end + 1.0, t_end});
  };
  write(dir / "without", false);
  write(dir / "with", true);
  EXPECT_NE(read_error(dir / "without").find("steps.csv is incomplete"), std::string::npos)
      << read_error(dir / "without");
  EXPECT_FALSE(fs::exists(dir / "without" / "static.csv"));
  const rig::Run back = read_run(dir / "with");
  ASSERT_EQ(back.static_windows.size(), 1u);
  EXPECT_EQ(back.static_windows[0].start_s, step_end + 1.0);
  EXPECT_EQ(back.static_windows[0].end_s, t_end);
}

// GIVEN static.csv rows that are not windows in time order inside the data
// THEN the reader names the file, the line and what is wrong
TEST(RunFormat, BadStaticRowsAreNamed) {
  const fs::path dir = write_small_run("static-bad");
  auto err = [&](const std::string& text) {
    test::write_text(dir / "static.csv", text);
    return read_error(dir);
  };
  EXPECT_NE(err("start_s,end_s\n5,5\n").find("static.csv:2: start_s 5 must be before end_s 5"),
            std::string::npos);
  EXPECT_NE(err("start_s,end_s\n1,4\n3,6\n").find("static.csv:3: start_s 3 is before the previous"),
            std::string::npos);
  EXPECT_NE(err("start_s,end_s\n1,inf\n").find("static.csv:2"), std::string::npos);
  EXPECT_NE(err("start,end\n").find("static.csv:1: header"), std::string::npos);
  EXPECT_NE(err("start_s,end_s\n1,1e6\n").find("static.csv: window [1, 1000000] s lies outside"),
            std::string::npos);
}
