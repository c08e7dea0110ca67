// Scenarios: the built-in paper scenario, its TOML twin, and bad input.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "rig/sim/scenario.h"
#include "sim_test_util.h"

namespace rig::sim {
namespace {

std::string error_of(const std::string& text) {
  try {
    parse_scenario_text(text, "scn.toml", ".");
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(Scenario, PaperTomlEqualsTheBuiltInPaperScenario) {
  const Scenario a = paper_scenario();
  const Scenario b = read_scenario_file(std::string(RIG_SIM_SCENARIO_DIR) + "/paper.toml");
  EXPECT_EQ(a.name, b.name);
  EXPECT_DOUBLE_EQ(a.site.latitude_rad, b.site.latitude_rad);
  EXPECT_DOUBLE_EQ(a.site.gravity_mps2, b.site.gravity_mps2);
  EXPECT_DOUBLE_EQ(a.site.earth_rate_radps, b.site.earth_rate_radps);
  EXPECT_EQ(a.geometry, b.geometry);
  EXPECT_DOUBLE_EQ(a.stop_error_sigma_rad, b.stop_error_sigma_rad);
  EXPECT_DOUBLE_EQ(a.encoder_lsb_rad, b.encoder_lsb_rad);
  EXPECT_DOUBLE_EQ(a.imu_rate_hz, b.imu_rate_hz);
  for (int i = 0; i < kNumParams; ++i)
    EXPECT_NEAR(a.errors.k[i], b.errors.k[i], 1e-15 * std::abs(a.errors.k[i])) << kParamNames[i];
  EXPECT_DOUBLE_EQ(a.noise.accel_sigma_1s_mps2, b.noise.accel_sigma_1s_mps2);
  EXPECT_DOUBLE_EQ(a.noise.gyro_sigma_1s_radps, b.noise.gyro_sigma_1s_radps);
  EXPECT_DOUBLE_EQ(a.timing.align_s, b.timing.align_s);
  EXPECT_DOUBLE_EQ(a.timing.dwell_s, b.timing.dwell_s);
  EXPECT_DOUBLE_EQ(a.timing.rate_radps, b.timing.rate_radps);
  EXPECT_DOUBLE_EQ(a.timing.accel_radps2, b.timing.accel_radps2);
  EXPECT_EQ(a.plan.step_count(), b.plan.step_count());
  for (int i = 0; i < kNumAxes; ++i) {
    EXPECT_DOUBLE_EQ(a.axes[i].max_rate_radps, b.axes[i].max_rate_radps);
    EXPECT_DOUBLE_EQ(a.axes[i].max_accel_radps2, b.axes[i].max_accel_radps2);
    EXPECT_DOUBLE_EQ(a.axes[i].in_position_window_rad, b.axes[i].in_position_window_rad);
  }
}

TEST(Scenario, PaperPresetIsTable2OfTheReference) {
  std::ifstream in(std::string(RIG_TEST_DATA_DIR) + "/paper-results.json");
  ASSERT_TRUE(in);
  const auto j = nlohmann::json::parse(in);
  const auto& t = j["table2_preset"];
  const Scenario s = paper_scenario();
  for (int i = 0; i < kNumParams; ++i) {
    const std::string name(kParamNames[i]);
    double want = 0;
    if (t.contains(name + "_ppm")) want = t[name + "_ppm"].get<double>() * kPpm;
    if (t.contains(name + "_ug")) want = t[name + "_ug"].get<double>() * kMicroG;
    if (t.contains(name + "_arcmin")) want = t[name + "_arcmin"].get<double>() * kArcmin;
    if (t.contains(name + "_dph")) want = t[name + "_dph"].get<double>() * kDegPerHour;
    EXPECT_NEAR(s.errors.k[i], want, 1e-15 * std::abs(want)) << name;
  }
  const auto& c = j["simulation_conditions"];
  EXPECT_DOUBLE_EQ(s.site.gravity_mps2, c["gravity_mps2"].get<double>());
  EXPECT_DOUBLE_EQ(s.site.earth_rate_radps, c["earth_rate_dph"].get<double>() * kDegPerHour);
  EXPECT_DOUBLE_EQ(s.site.latitude_rad, c["latitude_deg"].get<double>() * kDeg);
  EXPECT_DOUBLE_EQ(s.stop_error_sigma_rad,
                   c["turntable_angle_error_arcsec"].get<double>() * kArcsec);
  EXPECT_DOUBLE_EQ(s.timing.rate_radps, c["outer_axis_rate_dps"].get<double>() * kDeg);
  EXPECT_DOUBLE_EQ(s.noise.accel_sigma_1s_mps2, c["accel_noise_ug"].get<double>() * kMicroG);
  EXPECT_DOUBLE_EQ(s.noise.gyro_sigma_1s_radps, c["gyro_noise_dph"].get<double>() * kDegPerHour);
}

TEST(Scenario, FileOverridesOnlyTheKeysGiven) {
  const Scenario s = parse_scenario_text(R"(
[site]
latitude_deg = -33.9
standard_earth = true
[imu]
rate_hz = 50
[imu.errors]
preset = "zero"
Bgx_radps = 1e-6
Mgxy_arcsec = 3
[turntable]
wrap_angles = true
[turntable.inner]
min_deg = -10
max_deg = 350
)",
                                         "x.toml", ".");
  EXPECT_DOUBLE_EQ(s.site.latitude_rad, -33.9 * kDeg);
  EXPECT_DOUBLE_EQ(s.imu_rate_hz, 50);
  EXPECT_DOUBLE_EQ(s.errors.k[Bgx], 1e-6);
  EXPECT_DOUBLE_EQ(s.errors.k[Mgxy], 3 * kArcsec);
  EXPECT_EQ(s.errors.k[dKax], 0.0);
  EXPECT_TRUE(s.wrap_angles);
  EXPECT_TRUE(s.axes[Axis::inner].soft_limited);
  EXPECT_DOUBLE_EQ(s.timing.dwell_s, 300.0);  // untouched
  const RunInfo info = run_info(s);
  EXPECT_FALSE(info.gravity_given);
  EXPECT_FALSE(info.earth_rate_given);
  EXPECT_DOUBLE_EQ(info.site.gravity_mps2, wgs84_normal_gravity(-33.9 * kDeg, 0.0));
  EXPECT_DOUBLE_EQ(info.site.earth_rate_radps, kEarthRateWgs84);
}

TEST(Scenario, BadInputNamesFileKeyAndFix) {
  EXPECT_NE(error_of("[imu]\nrat_hz = 100\n").find("scn.toml:2: imu.rat_hz is not a known key"),
            std::string::npos);
  EXPECT_NE(error_of("[imu]\nrate_hz = 5000\n").find("imu.rate_hz = 5000 is out of range"),
            std::string::npos);
  EXPECT_NE(error_of("[imu]\nrate_hz = 10\n").find("50 to 2000"), std::string::npos);
  EXPECT_NE(error_of("[plan]\nrate_dps = -1\n").find("plan.rate_dps = -1 must be > 0"),
            std::string::npos);
  EXPECT_NE(error_of("[plan]\nrate_dps = 50\n").find("exceeds turntable.outer.max_rate_dps"),
            std::string::npos);
  EXPECT_NE(
      error_of("[site]\nlatitude_deg = \"north\"\n").find("site.latitude_deg must be a number"),
      std::string::npos);
  EXPECT_NE(error_of("[imu.errors]\nBax_ppm = 3\n").find("_ug or _mps2"), std::string::npos);
  EXPECT_NE(error_of("[imu.errors]\nFoo_ppm = 3\n").find("imu.errors.Foo_ppm"), std::string::npos);
  EXPECT_NE(
      error_of("[turntable]\ngeometry = \"diagonal\"\n").find("\"horizontal\" or \"vertical\""),
      std::string::npos);
  EXPECT_NE(error_of("[turntable.outer]\nmax_accel_dps2 = 0\n").find("max_accel_dps2"),
            std::string::npos);
  EXPECT_NE(error_of("[plan]\nfile = \"/no/such/plan.toml\"\n").find("/no/such/plan.toml"),
            std::string::npos);
  EXPECT_NE(error_of("nme = 1\n").find("nme is not a known key"), std::string::npos);
  EXPECT_NE(error_of("[site\n").find("scn.toml:1"), std::string::npos);
}

TEST(Scenario, PerSampleNoiseConventionIsConvertedToOneSecondAverages) {
  // GIVEN the paper read per sample (10 ug, 0.01 deg/h per 200-Hz sample)
  // WHEN loaded THEN the 1-s-average sigma is sqrt(200) times smaller, the
  // convention is kept for reporting, and nothing else differs from paper
  const Scenario p = paper_scenario();
  const Scenario s =
      read_scenario_file(std::string(RIG_SIM_SCENARIO_DIR) + "/paper-per-sample.toml");
  EXPECT_EQ(s.noise_convention, NoiseConvention::per_sample);
  EXPECT_NEAR(s.noise.accel_sigma_1s_mps2, p.noise.accel_sigma_1s_mps2 / std::sqrt(200.0), 1e-18);
  EXPECT_NEAR(s.noise.gyro_sigma_1s_radps, p.noise.gyro_sigma_1s_radps / std::sqrt(200.0), 1e-22);
  EXPECT_EQ(s.errors.k, p.errors.k);
  EXPECT_EQ(s.stop_error_sigma_rad, p.stop_error_sigma_rad);
  // The conversion uses the file's own rate, wherever rate_hz is written.
  const Scenario q = parse_scenario_text(
      "[imu.noise]\nconvention = \"per_sample\"\naccel_ug = 10\n[imu]\nrate_hz = 400\n", "q.toml",
      ".");
  EXPECT_NEAR(q.noise.accel_sigma_1s_mps2, 10 * kMicroG / 20.0, 1e-18);
  EXPECT_NE(
      error_of("[imu.noise]\nconvention = \"per_second\"\n")
          .find("imu.noise.convention = \"per_second\" is unknown; use \"one_second_average\""),
      std::string::npos);
}

TEST(Scenario, PlanFileIsResolvedRelativeToTheScenario) {
  const auto dir = testing::temp_dir("scn");
  testing::write_text(dir / "p.toml",
                      "[[position]]\nmiddle_deg = 90\n[[position.rotation]]\nangle_deg = 90\n");
  testing::write_text(dir / "s.toml", "[plan]\nfile = \"p.toml\"\nalign_s = 10\n");
  const Scenario s = read_scenario_file(dir / "s.toml");
  EXPECT_EQ(s.plan.step_count(), 1);
  EXPECT_DOUBLE_EQ(s.timing.align_s, 10);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace rig::sim
