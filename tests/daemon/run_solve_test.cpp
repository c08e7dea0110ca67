// rigd's calibration at the end of a run applies the quality checks of
// `rigcal solve`: an honest recording is calibrated, one with an impossible
// sample keeps its data but gets no calibration.json (issue 12, finding 6).
#include "rig/daemon/run_solve.h"

#include "rig/calib/kalman_solver.h"
#include "rig/proto/run_format.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

/// The independent simulator's noisy run (tests/data), copied to `name`.
fs::path foreign_noisy_run(const std::string& name) {
  const fs::path root =
      fs::temp_directory_path() / ("rigd-run-solve-" + std::to_string(::getpid()));
  const fs::path src = root / "run-noisy";
  if (!fs::exists(src)) {
    fs::create_directories(root);
    const std::string cmd =
        "tar xzf " RIG_TEST_DATA_DIR "/foreign-runs-50hz.tar.gz -C " + root.string();
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  }
  const fs::path dst = root / name;
  fs::remove_all(dst);
  fs::copy(src, dst);
  return dst;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Replaces the dv_z cell (the last column) of imu.csv line `line_no`.
void set_dv_z(const fs::path& run, int line_no, const std::string& value) {
  std::vector<std::string> lines;
  {
    std::ifstream in(run / "imu.csv");
    for (std::string l; std::getline(in, l);) lines.push_back(l);
  }
  ASSERT_GT(static_cast<int>(lines.size()), line_no);
  std::string& l = lines[static_cast<size_t>(line_no - 1)];
  l = l.substr(0, l.rfind(',') + 1) + value;
  std::ofstream out(run / "imu.csv");
  for (const auto& x : lines) out << x << "\n";
}

}  // namespace

// GIVEN the independent simulator's noisy 16-step run
// WHEN rigd solves it at the end of the run
// THEN calibration.json and report.txt are written and the solve is "done"
TEST(RunSolve, AnHonestRecordingIsCalibrated) {
  const fs::path run = foreign_noisy_run("honest");
  const auto r = rig::daemon::solve_run_directory(run, "honest");
  EXPECT_EQ(r.value("solve", ""), "done") << r.dump();
  EXPECT_TRUE(fs::exists(run / "calibration.json"));
  EXPECT_NE(read_text(run / "report.txt").find("systematic calibration"), std::string::npos);
}

// GIVEN the same run with one accelerometer increment of 1e5 m/s (line 50001)
// WHEN rigd solves it
// THEN the solve is "rejected" naming imu.csv:50001, no calibration.json is
//      written, the recording is untouched and report.txt says how to force it
TEST(RunSolve, AnOutlierSampleIsRefusedAndTheRecordingKept) {
  const fs::path run = foreign_noisy_run("outlier");
  set_dv_z(run, 50001, "1e5");
  const std::string imu_before = read_text(run / "imu.csv");
  const auto r = rig::daemon::solve_run_directory(run, "outlier");
  EXPECT_EQ(r.value("solve", ""), "rejected") << r.dump();
  ASSERT_TRUE(r.contains("solve_problems")) << r.dump();
  EXPECT_NE(r["solve_problems"].dump().find("imu.csv:50001"), std::string::npos) << r.dump();
  EXPECT_FALSE(fs::exists(run / "calibration.json"));
  EXPECT_EQ(read_text(run / "imu.csv"), imu_before);
  const std::string report = read_text(run / "report.txt");
  EXPECT_NE(report.find("--force"), std::string::npos) << report;
}

/// The noisy run cut to its first `keep_steps` steps (the recording ends
/// with the last one's dwell), as a run aborted there.
static fs::path aborted_run(const std::string& name, int keep_steps) {
  const fs::path run = foreign_noisy_run(name);
  const auto keep = [&](const char* file, auto&& wanted) {
    std::vector<std::string> lines;
    std::ifstream in(run / file);
    for (std::string l; std::getline(in, l);)
      if (lines.empty() || wanted(l)) lines.push_back(l);
    std::ofstream out(run / file);
    for (const auto& l : lines) out << l << "\n";
  };
  int steps = 0;
  double end_s = 0;
  keep("steps.csv", [&](const std::string& l) {
    if (++steps > keep_steps) return false;
    end_s = std::stod(l.substr(l.rfind(',') + 1));  // dwell_end_s
    return true;
  });
  for (const char* f : {"imu.csv", "table.csv"})
    keep(f, [&](const std::string& l) { return std::stod(l) <= end_s; });
  return run;
}

// GIVEN the same run cut to its first 4 steps, as a run of 16 aborted after 4
// WHEN rigd solves it
// THEN the solve fails saying the run was aborted after 4 of 16 steps, not
//      that the plan needs more rotations (before: "the plan leaves ...
//      unobservable ...; add rotations that excite them")
TEST(RunSolve, AnAbortedRunsRankDeficiencyIsPutDownToTheAbort) {
  const fs::path run = aborted_run("aborted", 4);
  const auto r = rig::daemon::solve_run_directory(run, "aborted", 16);
  EXPECT_EQ(r.value("solve", ""), "failed") << r.dump();
  const std::string err = r.value("solve_error", "");
  EXPECT_NE(err.find("the run was aborted after 4 of 16 steps"), std::string::npos) << err;
  EXPECT_NE(err.find("unobservable (rank"), std::string::npos) << err;
  EXPECT_EQ(err.find("add rotations"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(run / "calibration.json"));
}

// GIVEN the same run cut to 4 of 16 steps WHEN rigd solves it with method =
// "kalman" THEN the Kalman filter's "the run leaves ... unobservable" is put
// down to the abort too
TEST(RunSolve, AnAbortedRunsRankDeficiencyIsPutDownToTheAbortForKalman) {
  const fs::path run = aborted_run("aborted-kalman", 4);
  const auto r = rig::daemon::solve_run_directory(run, "aborted-kalman", 16, {{"kalman"}, {}});
  EXPECT_EQ(r.value("solve", ""), "failed") << r.dump();
  EXPECT_EQ(r.value("solve_method", ""), "kalman") << r.dump();
  const std::string err = r.value("solve_error", "");
  EXPECT_NE(err.find("the run was aborted after 4 of 16 steps: the steps recorded leave "),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("for the Kalman filter"), std::string::npos) << err;
  EXPECT_EQ(err.find("add rotations"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(run / "calibration.json"));
}

// GIVEN the same run WHEN rigd solves it with [calibration] terms =
// "core+Ka2" THEN calibration.json holds Ka2 with sigma, the term set and
// the covariance, and report.txt (what `rigctl result` prints) lists every
// estimated term with its sigma
TEST(RunSolve, TermSetReachesCalibrationAndReport) {
  const fs::path run = foreign_noisy_run("terms");
  const auto result = rig::daemon::solve_run_directory(
      run, "terms", 0, {{"systematic"}, rig::TermSet::parse("core+Ka2")});
  ASSERT_EQ(result.value("solve", ""), "done") << result.dump();
  const std::string cal = read_text(run / "calibration.json");
  EXPECT_NE(cal.find("\"terms\": \"core+Ka2\""), std::string::npos) << cal;
  EXPECT_NE(cal.find("\"covariance\""), std::string::npos);
  const std::string report = read_text(run / "report.txt");
  EXPECT_NE(report.find("terms core+Ka2"), std::string::npos) << report;
  for (const char* name : {"dKax", "Bgz", "Ka2x", "Ka2y", "Ka2z"})
    EXPECT_NE(report.find(std::string(name) + " "), std::string::npos) << name << "\n" << report;
  fs::remove_all(run);
}

// GIVEN the same run WHEN rigd solves it with [calibration] method =
// "kalman", terms = "core+Ka2" THEN calibration.json is the Kalman
// estimator's (method, term set, every term and sigma as solve_kalman gives
// them on the run), the outcome names the method and the term set, and
// report.txt (what `rigctl result` prints) heads its table with the method
// and lists every estimated term with its sigma
TEST(RunSolve, KalmanMethodWritesTheKalmanCalibration) {
  const fs::path run = foreign_noisy_run("kalman");
  const auto result = rig::daemon::solve_run_directory(
      run, "kalman", 0, {{"kalman"}, rig::TermSet::parse("core+Ka2")});
  ASSERT_EQ(result.value("solve", ""), "done") << result.dump();
  EXPECT_EQ(result.value("solve_method", ""), "kalman");
  EXPECT_EQ(result.value("solve_terms", ""), "core+Ka2");
  const rig::Calibration cal = rig::read_calibration(run / "calibration.json");
  EXPECT_EQ(cal.method, "kalman");
  EXPECT_EQ(cal.terms.str(), "core+Ka2");
  rig::KalmanSolveOptions ko;
  ko.terms = rig::TermSet::parse("core+Ka2");
  const rig::KalmanResult k = rig::solve_kalman(rig::read_run(run), ko);
  const rig::TermVec est = cal.all_errors().k;
  for (int i : ko.terms.indices()) {
    const double sigma = i < rig::kNumParams ? cal.sigma[i] : cal.extended_sigma[i];
    EXPECT_EQ(est[i], k.estimate_all.k[i]) << rig::kTermNames[i];
    EXPECT_EQ(sigma, k.sigma_all[i]) << rig::kTermNames[i];
    EXPECT_GT(sigma, 0.0) << rig::kTermNames[i];
  }
  const std::string text = read_text(run / "calibration.json");
  EXPECT_NE(text.find("\"innovations\""), std::string::npos);  // the Kalman diagnostics
  EXPECT_NE(text.find("\"separated\""), std::string::npos);
  const std::string report = read_text(run / "report.txt");
  EXPECT_NE(report.find("rigd run kalman: kalman calibration (16 steps, "), std::string::npos)
      << report;
  EXPECT_NE(report.find("terms core+Ka2)"), std::string::npos) << report;
  for (const char* name : {"dKax", "Mgzy", "Bgz", "Ka2x", "Ka2y", "Ka2z"})
    EXPECT_NE(report.find(std::string(name) + " "), std::string::npos) << name << "\n" << report;
  fs::remove_all(run);
}

// GIVEN the same run WHEN rigd solves it with methods = ["kalman",
// "systematic"] THEN calibration.json is the Kalman one with the slope
// method's beside it under "systematic" (its own method, terms and sigma),
// and report.txt shows both tables, each headed by its method
TEST(RunSolve, TwoMethodsWriteTheFirstAndTheOtherBesideIt) {
  const fs::path run = foreign_noisy_run("both");
  const auto result =
      rig::daemon::solve_run_directory(run, "both", 0, {{"kalman", "systematic"}, {}});
  ASSERT_EQ(result.value("solve", ""), "done") << result.dump();
  EXPECT_EQ(result.value("solve_method", ""), "kalman");
  const nlohmann::json cj = nlohmann::json::parse(read_text(run / "calibration.json"));
  EXPECT_EQ(cj.value("method", ""), "kalman");
  ASSERT_TRUE(cj.contains("systematic")) << cj.dump();
  const nlohmann::json& sys = cj["systematic"];
  EXPECT_EQ(sys.value("method", ""), "systematic");
  EXPECT_EQ(sys.value("terms", ""), "core");
  EXPECT_TRUE(sys.contains("fits"));  // the slope method's diagnostics
  // The slope method's sigma is the larger (the Kalman filter uses every sample).
  EXPECT_GT(sys["sigma"]["Bgz"].get<double>(), cj["sigma"]["Bgz"].get<double>());
  const std::string report = read_text(run / "report.txt");
  const size_t kal = report.find(": kalman calibration (16 steps");
  const size_t slope = report.find("\nsystematic calibration (16 steps");
  ASSERT_NE(kal, std::string::npos) << report;
  ASSERT_NE(slope, std::string::npos) << report;
  EXPECT_LT(kal, slope);
  EXPECT_NE(report.find("beside it"), std::string::npos) << report;
  fs::remove_all(run);
}
