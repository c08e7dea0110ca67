// Allan deviation and IEEE 952 coefficients against the emulator's noise,
// whose coefficients are known (sim/README.md "Noise convention").
#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "rig/calib/allan.h"
#include "rig/sim/normal_rng.h"
#include "rig/sim/record.h"
#include "rig/sim/scenario.h"

using namespace rig;
using namespace rig::calib;

namespace {

const std::string kStaticScenario = RIG_TEST_DATA_DIR "/../../sim/scenarios/static-2h.toml";

rig::Run emulate(const sim::Scenario& s, uint64_t seed) {
  sim::MemoryRunSink sink(static_cast<size_t>(sim::expected_imu_samples(s)));
  sim::simulate(s, seed, sink);
  return std::move(sink.run);
}

/// The static scenario with only the noise given.
sim::Scenario static_scenario(const sim::ImuNoise& noise) {
  sim::Scenario s = sim::read_scenario_file(kStaticScenario);
  s.noise = noise;
  return s;
}

void expect_within(const NoiseCoefficient& c, double truth, double rel, const std::string& what) {
  EXPECT_TRUE(c.visible) << what;
  EXPECT_NEAR(c.value / truth, 1.0, rel) << what << ": " << c.value << " truth " << truth;
  EXPECT_LE(c.low, truth) << what << " interval " << c.low << " .. " << c.high;
  EXPECT_GE(c.high, truth) << what << " interval " << c.low << " .. " << c.high;
}

}  // namespace

// GIVEN a short series of increments
// THEN the overlapping Allan deviation equals its definition, term by term
TEST(Allan, OverlappingAdevIsTheDefinition) {
  sim::NormalRng rng(7);
  std::vector<double> inc(200);
  for (double& x : inc) x = 1e-3 + rng.normal();
  const double dt = 0.01;
  const auto curve = overlapping_adev({inc}, dt);
  ASSERT_FALSE(curve.empty());
  for (const AllanPoint& p : curve) {
    const auto m = static_cast<size_t>(std::llround(p.tau_s / dt));
    double sum = 0;
    size_t n = 0;
    for (size_t k = 0; k + 2 * m <= inc.size(); ++k, ++n) {
      double a = 0, b = 0;  // mean rates over the two adjacent clusters
      for (size_t i = 0; i < m; ++i) {
        a += inc[k + i];
        b += inc[k + m + i];
      }
      const double d = (b - a) / p.tau_s;
      sum += d * d;
    }
    EXPECT_NEAR(p.adev, std::sqrt(sum / (2.0 * static_cast<double>(n))), 1e-9 * p.adev)
        << "m = " << m;
    EXPECT_NEAR(p.clusters, std::floor(200.0 / static_cast<double>(m)), 0.0);
  }
  EXPECT_LE(curve.back().tau_s, 200 * dt / 3);
}

// GIVEN two hours at rest, 200 Hz, white noise, output quantisation and a
// rate random walk of known coefficients (static-2h scenario)
// THEN N within 5 %, Q within 25 % and K within 40 % of the truth, each
//      truth inside its interval, for every gyro and accelerometer axis;
//      and the bias-instability term is not claimed
TEST(Allan, WhiteQuantisationAndRandomWalkMatchTheEmulatorsTruth) {
  sim::ImuNoise n;
  n.gyro_sigma_1s_radps = 0.01 * kDegPerHour;
  n.accel_sigma_1s_mps2 = 10 * kMicroG;
  // Quantisation dithered by the white noise (LSB = 2 sigma per sample), so
  // that its error is white and Q = LSB / sqrt(12) holds; visible below ~0.02 s.
  n.dtheta_lsb_rad = 2 * n.gyro_sigma_1s_radps * std::sqrt(1.0 / 200);
  n.dv_lsb_mps = 2 * n.accel_sigma_1s_mps2 * std::sqrt(1.0 / 200);
  n.gyro_rate_random_walk_radps_sqrts = 0.005 * kDegPerHour / 60;
  n.accel_rate_random_walk_mps2_sqrts = 5 * kMicroG / 60;
  const rig::Run run = emulate(static_scenario(n), 3);
  const auto t0 = std::chrono::steady_clock::now();
  const AllanResult r = allan_analysis(run);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("Allan: %.0f s static at %.0f Hz, 6 axes in %.3f s\n", r.total_static_s, r.rate_hz,
              s);
  EXPECT_GE(r.longest_window_s, 7199.0);
  for (int ax = 0; ax < 3; ++ax) {
    const std::string a = std::string(1, static_cast<char>('x' + ax));
    expect_within(r.gyro[ax].coef.N, n.gyro_sigma_1s_radps, 0.05, "gyro N " + a);
    expect_within(r.gyro[ax].coef.Q, n.dtheta_lsb_rad / std::sqrt(12.0), 0.25, "gyro Q " + a);
    expect_within(r.gyro[ax].coef.K, n.gyro_rate_random_walk_radps_sqrts, 0.4, "gyro K " + a);
    EXPECT_FALSE(r.gyro[ax].coef.B.visible) << a;
    expect_within(r.accel[ax].coef.N, n.accel_sigma_1s_mps2, 0.05, "accel N " + a);
    expect_within(r.accel[ax].coef.Q, n.dv_lsb_mps / std::sqrt(12.0), 0.25, "accel Q " + a);
    expect_within(r.accel[ax].coef.K, n.accel_rate_random_walk_mps2_sqrts, 0.4, "accel K " + a);
  }
}

// GIVEN two hours at rest with white noise and a Gauss-Markov bias of
// sigma 0.003 deg/h, correlation 100 s (flat bottom ~ 0.617 sigma at ~190 s)
// THEN the bias instability B is 0.93 sigma within 30 %
TEST(Allan, GaussMarkovBiasGivesTheBiasInstability) {
  sim::ImuNoise n;
  n.gyro_sigma_1s_radps = 0.01 * kDegPerHour;
  n.accel_sigma_1s_mps2 = 10 * kMicroG;
  n.gyro_bias_instability_radps = 0.003 * kDegPerHour;
  n.accel_bias_instability_mps2 = 3 * kMicroG;
  n.bias_correlation_s = 100;
  const AllanResult r = allan_analysis(emulate(static_scenario(n), 5));
  for (int ax = 0; ax < 3; ++ax) {
    const std::string a = std::string(1, static_cast<char>('x' + ax));
    expect_within(r.gyro[ax].coef.B, 0.93 * n.gyro_bias_instability_radps, 0.3, "gyro B " + a);
    expect_within(r.accel[ax].coef.B, 0.93 * n.accel_bias_instability_mps2, 0.3, "accel B " + a);
    EXPECT_NEAR(r.gyro[ax].coef.N.value / n.gyro_sigma_1s_radps, 1.0, 0.1) << a;
  }
}

// GIVEN the paper's run (16 steps, 300 s dwells and alignments, paper noise)
// THEN the random walks over its dwells match the emulator's white noise
//      within 5 %, and the JSON carries the IEEE units
TEST(Allan, PaperRunDwellsGiveTheWhiteNoise) {
  sim::Scenario s = sim::paper_scenario();
  s.imu_rate_hz = 100;
  const rig::Run run = emulate(s, 2);
  const AllanResult r = allan_analysis(run);
  EXPECT_EQ(r.windows, 20);  // 16 dwells + 4 alignments after a position move
  for (int ax = 0; ax < 3; ++ax) {
    EXPECT_NEAR(r.gyro[ax].coef.N.value / s.noise.gyro_sigma_1s_radps, 1.0, 0.05) << ax;
    EXPECT_NEAR(r.accel[ax].coef.N.value / s.noise.accel_sigma_1s_mps2, 1.0, 0.05) << ax;
  }
  const auto j = nlohmann::json::parse(allan_json(r));
  EXPECT_EQ(j["format"], "rig-allan/1");
  EXPECT_EQ(j["gyro"]["x"]["coefficients"]["N"]["unit"], "deg/sqrt(h)");
  EXPECT_NEAR(j["gyro"]["x"]["coefficients"]["N"]["value"].get<double>(), 0.01 / 60, 0.0005 / 60);
  EXPECT_EQ(j["accel"]["z"]["coefficients"]["B"]["unit"], "ug");
  const Figure f = allan_figure(r, "t");
  ASSERT_EQ(f.panels.size(), 2u);
  EXPECT_TRUE(f.panels[0].log_x && f.panels[0].log_y);
}

// GIVEN a run whose static windows are all shorter than the minimum
// THEN allan_analysis refuses it naming the run and the fix
TEST(Allan, NoStaticWindowIsAnInputError) {
  sim::Scenario s = sim::paper_scenario();
  s.imu_rate_hz = 50;
  s.timing.align_s = s.timing.dwell_s = 5;
  const rig::Run run = emulate(s, 1);
  try {
    allan_analysis(run, 10.0);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no static window"), std::string::npos) << e.what();
  }
}

// GIVEN the static-2h scenario file as shipped
// THEN every gyro term of IEEE 952 shows on its curve
TEST(Allan, TheStaticScenarioShowsEveryGyroTerm) {
  const AllanResult r = allan_analysis(emulate(sim::read_scenario_file(kStaticScenario), 1));
  for (int ax = 0; ax < 3; ++ax) {
    EXPECT_TRUE(r.gyro[ax].coef.Q.visible) << ax;
    EXPECT_TRUE(r.gyro[ax].coef.N.visible) << ax;
    EXPECT_TRUE(r.gyro[ax].coef.K.visible || r.gyro[ax].coef.B.visible) << ax;
  }
}

// GIVEN a plan with a 600 s static window and 20 s alignment and dwell,
//       recorded to files (rigsim record's sink) and read back
// WHEN the Allan deviation is taken (rigcal allan: read_run, allan_analysis)
// THEN the static window from static.csv is its longest window and the
//      curve reaches a third of it, far beyond the 20 s windows
TEST(Allan, APlansStaticWindowIsTheLongestWindow) {
  sim::Scenario s = sim::paper_scenario();
  s.imu_rate_hz = 50;
  s.timing.align_s = s.timing.dwell_s = 20;
  s.timing.rate_radps = 10 * kDeg;
  s.plan = parse_plan_text(
      "[[position]]\nouter_deg = 0\nstatic_s = 600\n  [[position.rotation]]\n  angle_deg = 90\n",
      "static-plan.toml");
  const auto dir =
      std::filesystem::temp_directory_path() / ("rig_allan_static_" + std::to_string(::getpid()));
  {
    sim::FileRunSink sink(dir);
    sim::simulate(s, 4, sink);
  }
  const rig::Run run = read_run(dir);
  ASSERT_EQ(run.static_windows.size(), 1u);
  const AllanResult r = allan_analysis(run);
  EXPECT_EQ(r.windows, 3);  // the static window, the alignment and the dwell
  EXPECT_NEAR(r.longest_window_s, 600.0, 2.0 / s.imu_rate_hz);
  EXPECT_GT(r.gyro[0].curve.back().tau_s, 150.0);
  EXPECT_NEAR(r.gyro[0].coef.N.value / s.noise.gyro_sigma_1s_radps, 1.0, 0.1);
  std::filesystem::remove_all(dir);
}
