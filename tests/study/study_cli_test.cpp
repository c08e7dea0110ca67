// rigcal montecarlo / compare / navtest end to end on a short scenario:
// the documented JSON shapes, the CSVs, the figures, the exit codes.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

#include "rig/base/imu_errors.h"
#include "study_test_util.h"

namespace rig {
namespace {

using study_test::fresh_dir;
using study_test::is_png;
using study_test::rigcal;

nlohmann::json read_json(const std::filesystem::path& f) {
  std::ifstream in(f);
  return nlohmann::json::parse(in);
}

std::filesystem::path short_scenario_file(const std::filesystem::path& dir) {
  const auto f = dir / "short.toml";
  std::ofstream(f) << study_test::short_scenario_toml();
  return f;
}

TEST(MonteCarloCli, WritesDocumentedShapeCsvAndFigures) {
  // GIVEN a short scenario WHEN 4 runs are studied on 2 jobs
  // THEN montecarlo.json is {"runs", "parameters", "separated",
  // "estimators"} with the 21 parameters each {rms, mean, sigma}, and one
  // object per estimator (method, terms, the same parameters); the CSV has a
  // row per run; two PNGs
  const auto dir = fresh_dir("mc_cli");
  const auto sc = short_scenario_file(dir);
  ASSERT_EQ(rigcal("montecarlo -q --scenario " + sc.string() + " --runs 4 --jobs 2 --seed 3 -o " +
                       (dir / "out").string(),
                   dir / "log.txt"),
            0);
  const nlohmann::json j = read_json(dir / "out" / "montecarlo.json");
  ASSERT_EQ(j.size(), 4u);
  const auto& est = j.at("estimators");
  ASSERT_EQ(est.size(), 2u);
  EXPECT_EQ(est[0].at("method"), "systematic");
  EXPECT_EQ(est[1].at("method"), "separated");
  for (const auto& e : est) EXPECT_EQ(e.at("terms"), "core");
  EXPECT_EQ(est[0].at("parameters"), j.at("parameters"));
  EXPECT_EQ(est[1].at("parameters"), j.at("separated"));
  EXPECT_EQ(j.at("runs").get<int>(), 4);
  for (const char* method : {"parameters", "separated"}) {
    const auto& p = j.at(method);
    ASSERT_EQ(p.size(), static_cast<size_t>(kNumParams)) << method;
    for (auto name : kParamNames) {
      const auto& e = p.at(std::string(name));
      ASSERT_EQ(e.size(), 3u);
      EXPECT_GE(e.at("rms").get<double>(), 0.0);
      EXPECT_GT(e.at("sigma").get<double>(), 0.0) << method << " " << name;
      EXPECT_LE(std::abs(e.at("mean").get<double>()), e.at("rms").get<double>() * (1 + 1e-12));
    }
  }
  // SI: a scale-factor error of a few ppm is ~1e-6, not ~1.
  EXPECT_LT(j["parameters"]["dKax"]["rms"].get<double>(), 1e-3);
  std::ifstream csv(dir / "out" / "montecarlo_runs.csv");
  int lines = 0;
  for (std::string l; std::getline(csv, l);) ++lines;
  EXPECT_EQ(lines, 5);
  EXPECT_TRUE(is_png(dir / "out" / "montecarlo_systematic.png"));
  EXPECT_TRUE(is_png(dir / "out" / "montecarlo_separated.png"));
}

TEST(MonteCarloCli, KalmanAndATermSetAreMoreEstimatorObjects) {
  // GIVEN a short scenario WHEN 2 runs are studied with --method kalman and
  // --terms core+Ka2 THEN "estimators" holds systematic, separated, kalman
  // (its parameters the top-level "kalman", with the Cramer-Rao bound), the
  // slope method with core+Ka2 and the Kalman estimator with core+Ka2 (the
  // 24 terms each, {rms, mean, sigma}); stdout has the Kalman core+Ka2 table
  // with RMS, sigma and RMS/sigma per term
  const auto dir = fresh_dir("mc_cli_kalman");
  const auto sc = short_scenario_file(dir);
  ASSERT_EQ(rigcal("montecarlo -q --no-figures --method kalman --terms core+Ka2 --scenario " +
                       sc.string() + " --runs 2 --jobs 2 --seed 5 -o " + (dir / "out").string(),
                   dir / "log.txt"),
            0);
  const nlohmann::json j = read_json(dir / "out" / "montecarlo.json");
  const auto& est = j.at("estimators");
  ASSERT_EQ(est.size(), 5u);
  EXPECT_EQ(est[2].at("method"), "kalman");
  EXPECT_EQ(est[2].at("terms"), "core");
  EXPECT_EQ(est[2].at("parameters"), j.at("kalman"));
  EXPECT_GT(est[2]["parameters"]["Bax"].at("cramer_rao").get<double>(), 0.0);
  EXPECT_EQ(est[3].at("method"), "systematic");
  EXPECT_EQ(est[3].at("terms"), "core+Ka2");
  EXPECT_EQ(est[3].at("parameters").size(), static_cast<size_t>(kNumParams + 3));
  EXPECT_EQ(est[4].at("method"), "kalman");
  EXPECT_EQ(est[4].at("terms"), "core+Ka2");
  EXPECT_EQ(est[4].at("not_converged").get<int>(), 0);
  const auto& kp = est[4].at("parameters");
  ASSERT_EQ(kp.size(), static_cast<size_t>(kNumParams + 3));
  for (const auto& [name, e] : kp.items()) {
    ASSERT_EQ(e.size(), 3u) << name;
    EXPECT_GT(e.at("sigma").get<double>(), 0.0) << name;
    EXPECT_LE(std::abs(e.at("mean").get<double>()), e.at("rms").get<double>() * (1 + 1e-12))
        << name;
  }
  // The Kalman estimator over core+Ka2 is its own: its Ka2 sigma is below
  // the slope method's (it sees every sample), its core ones near its own 21's.
  for (const char* n : {"Ka2x", "Ka2y", "Ka2z"})
    EXPECT_LT(kp[n]["sigma"].get<double>(), est[3]["parameters"][n]["sigma"].get<double>()) << n;
  EXPECT_NEAR(kp["Bgz"]["sigma"].get<double>(), j["kalman"]["Bgz"]["sigma"].get<double>(),
              0.5 * j["kalman"]["Bgz"]["sigma"].get<double>());
  std::ifstream log(dir / "log.txt");
  const std::string out((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(out.find("Kalman estimator, terms core+Ka2 (0 not converged) beside Kalman-21"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("Ka2z"), std::string::npos) << out;
}

TEST(MonteCarloCli, LeverAndTgaSetsGoToTheKalmanEstimatorOnly) {
  // GIVEN --terms core+lever without --method kalman WHEN montecarlo starts
  // THEN exit 2 naming the slope method's limit and the fix, no montecarlo.json
  const auto dir = fresh_dir("mc_cli_kalman_lever");
  const auto sc = short_scenario_file(dir);
  EXPECT_EQ(rigcal("montecarlo -q --no-figures --terms core+lever --scenario " + sc.string() +
                       " --runs 2 -o " + (dir / "out").string(),
                   dir / "log.txt"),
            2);
  std::ifstream log(dir / "log.txt");
  const std::string out((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(out.find("--terms core+lever: the slope method cannot observe lever or tGA"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("add --method kalman"), std::string::npos) << out;
  EXPECT_FALSE(std::filesystem::exists(dir / "out" / "montecarlo.json"));
  // AND with --method kalman the set is solved by the Kalman estimator
  // alone: one more "estimators" object (kalman, core+lever), none for the
  // slope method, nothing refused
  ASSERT_EQ(rigcal("montecarlo -q --no-figures --method kalman --terms core+lever --scenario " +
                       sc.string() + " --runs 2 -o " + (dir / "out").string(),
                   dir / "log2.txt"),
            0);
  const nlohmann::json j = read_json(dir / "out" / "montecarlo.json");
  int kalman_lever = 0, slope_lever = 0;
  for (const auto& e : j["estimators"]) {
    if (e["terms"] != "core+lever") continue;
    (e["method"] == "kalman" ? kalman_lever : slope_lever) += 1;
    EXPECT_EQ(e["refused"], 0);
    EXPECT_TRUE(e["parameters"].contains("Lzz"));
  }
  EXPECT_EQ(kalman_lever, 1);
  EXPECT_EQ(slope_lever, 0);
}

TEST(CompareAndNavtestCli, TruthNavigatesBetterThanNone) {
  // GIVEN the calibrations of one short run (rigcal compare)
  // WHEN each navigates a resting IMU for 0.5 h (rigcal navtest)
  // THEN navtest.json names none, truth and each file's stem; the truth
  // beats no compensation; series and figures are written
  const auto dir = fresh_dir("nav_cli");
  const auto sc = short_scenario_file(dir);
  const auto out = dir / "out";
  ASSERT_EQ(
      rigcal("compare -q --scenario " + sc.string() + " -o " + out.string(), dir / "compare.txt"),
      0);
  EXPECT_TRUE(is_png(out / "compare_dwells_uncalibrated.png"));
  EXPECT_TRUE(is_png(out / "compare_dwells_systematic.png"));
  ASSERT_EQ(rigcal("navtest -q " + (out / "systematic.json").string() + " " +
                       (out / "separated.json").string() + " --scenario " + sc.string() +
                       " --hours 0.5 -o " + out.string(),
                   dir / "navtest.txt"),
            0);
  const nlohmann::json j = read_json(out / "navtest.json");
  ASSERT_EQ(j.size(), 1u);
  const auto& c = j.at("cases");
  ASSERT_EQ(c.size(), 4u);
  for (const char* n : {"none", "truth", "systematic", "separated"}) {
    ASSERT_TRUE(c.contains(n)) << n;
    ASSERT_EQ(c[n].size(), 4u);
    for (const char* k :
         {"att_x_max_arcsec", "att_y_max_arcsec", "att_z_max_arcmin", "vel_max_mps"})
      EXPECT_GE(c[n].at(k).get<double>(), 0.0);
  }
  for (const char* k : {"att_x_max_arcsec", "att_y_max_arcsec", "att_z_max_arcmin", "vel_max_mps"})
    EXPECT_LT(c["truth"][k].get<double>(), c["none"][k].get<double>()) << k;
  EXPECT_LT(c["systematic"]["vel_max_mps"].get<double>(), c["none"]["vel_max_mps"].get<double>());
  // navtest_vs_truth.json: the same keys for each case but truth, as the
  // difference from the truth case under the same noise; the systematic
  // calibration adds less heading error than none at all.
  const nlohmann::json d = read_json(out / "navtest_vs_truth.json");
  EXPECT_EQ(d.at("reference"), "truth");
  ASSERT_EQ(d.at("cases").size(), 3u);
  EXPECT_FALSE(d["cases"].contains("truth"));
  EXPECT_LT(d["cases"]["systematic"]["att_z_max_arcmin"].get<double>(),
            d["cases"]["none"]["att_z_max_arcmin"].get<double>());
  EXPECT_LE(d["cases"]["systematic"]["vel_max_mps"].get<double>(),
            c["systematic"]["vel_max_mps"].get<double>() + c["truth"]["vel_max_mps"].get<double>());
  EXPECT_TRUE(std::filesystem::exists(out / "navtest_truth.csv"));
  EXPECT_TRUE(is_png(out / "navtest_attitude.png"));
  EXPECT_TRUE(is_png(out / "navtest_velocity.png"));
}

TEST(StudyCli, BadInputExitsTwo) {
  // GIVEN bad arguments or files WHEN run THEN exit code 2 and one message
  const auto dir = fresh_dir("bad_cli");
  EXPECT_EQ(rigcal("montecarlo --runs 0 -o " + dir.string()), 2);
  EXPECT_EQ(rigcal("montecarlo --scenario /nonexistent/s.toml -o " + dir.string()), 2);
  EXPECT_EQ(rigcal("compare --scenario /nonexistent/s.toml -o " + dir.string()), 2);
  EXPECT_EQ(rigcal("navtest /nonexistent/cal.json -o " + dir.string()), 2);
  EXPECT_EQ(rigcal("navtest --hours -1 -o " + dir.string()), 2);
  std::ofstream(dir / "truth.json") << "{\"format\": \"rig-calibration/1\"}";
  EXPECT_EQ(rigcal("navtest --hours 0.01 " + (dir / "truth.json").string() + " -o " + dir.string()),
            2);
  std::ofstream(dir / "bad.toml") << "[imu]\nrate_hz = 5.0\n";
  EXPECT_EQ(rigcal("montecarlo --runs 2 --scenario " + (dir / "bad.toml").string() + " -o " +
                   dir.string()),
            2);
}

TEST(MonteCarloCli, RefusedRunsAreCountedAndLeftOut) {
  // GIVEN navgrade-extended (Ka2, lever arms, tGA; 20-s windows, 50 Hz)
  // WHEN studied with --method kalman --terms core+Ka2+lever+tGA
  // THEN the Kalman-21 estimator refuses every run (its innovation test: the
  //      core lacks the terms), counted with the reason in its "estimators"
  //      object, and the study goes on; the extended set refuses none
  const auto dir = fresh_dir("mc_cli_refused");
  const auto sc = dir / "ext.toml";
  {
    std::ifstream in(RIG_SOURCE_DIR "/sim/scenarios/navgrade-extended.toml");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    for (const char* key : {"rate_hz = 200.0", "align_s = 300.0", "dwell_s = 300.0"}) {
      const size_t at = text.find(key);
      ASSERT_NE(at, std::string::npos) << key;
      text.replace(at, std::string(key).size(),
                   key[0] == 'r' ? "rate_hz = 50.0" : std::string(key).substr(0, 10) + "20.0");
    }
    std::ofstream(sc) << text;
  }
  ASSERT_EQ(rigcal("montecarlo -q --no-figures --method kalman --terms core+Ka2+lever+tGA "
                   "--scenario " +
                       sc.string() + " --runs 2 -o " + (dir / "out").string(),
                   dir / "log.txt"),
            0);
  const nlohmann::json j = read_json(dir / "out" / "montecarlo.json");
  bool core_seen = false, ext_seen = false;
  for (const auto& e : j["estimators"]) {
    if (e["method"] != "kalman") continue;
    if (e["terms"] == "core") {
      core_seen = true;
      EXPECT_EQ(e["refused"], 2);
      EXPECT_EQ(e["refused_seeds"], nlohmann::json::array({1, 2}));  // run i: seed 1 + i
      EXPECT_NE(e["refusal"].get<std::string>().find("try --terms"), std::string::npos) << e;
    } else {
      ext_seen = true;
      EXPECT_EQ(e["terms"], "core+Ka2+lever+tGA");
      EXPECT_EQ(e["refused"], 0);
    }
  }
  EXPECT_TRUE(core_seen);
  EXPECT_TRUE(ext_seen);
}

TEST(MonteCarloCli, PlanFileReplacesTheScenariosPlan) {
  // GIVEN the short scenario, whose equal-interval plan observes the 21
  // WHEN studied with --plan of a one-rotation plan file
  // THEN the plan is the file's: the run leaves terms unobservable, exit 2
  //      naming them, no montecarlo.json
  const auto dir = fresh_dir("mc_cli_plan");
  const auto sc = short_scenario_file(dir);
  EXPECT_EQ(
      rigcal("montecarlo -q --no-figures --scenario " + sc.string() + " --runs 2 --plan " +
                 RIG_SOURCE_DIR + "/sim/scenarios/static-2h-plan.toml -o " + (dir / "out").string(),
             dir / "log.txt"),
      2);
  std::ifstream log(dir / "log.txt");
  const std::string out((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(out.find("unobservable"), std::string::npos) << out;
  EXPECT_FALSE(std::filesystem::exists(dir / "out" / "montecarlo.json"));
}

}  // namespace
}  // namespace rig
