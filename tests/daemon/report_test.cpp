// The end-of-run report's figures (rigd writes them beside report.txt).
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "daemon_test_util.h"
#include "rig/calib/figures.h"
#include "rig/daemon/run_solve.h"
#include "rig/proto/run_format.h"

namespace rig::daemon::test {
namespace {

/// A short emulated run (16 steps, 10 s windows, 50 Hz) recorded by rigsim.
fs::path short_run(const fs::path& dir) {
  const fs::path run_dir = dir / "run";
  const auto [rc, out] =
      run({bin("rigsim"), "record", "--scenario", "paper", "--seed", "3", "--align-s", "10",
           "--dwell-s", "10", "--rate-dps", "10", "--imu-rate-hz", "50", "-o", run_dir.string()},
          dir, 60s);
  EXPECT_EQ(rc, 0) << out;
  return run_dir;
}

// GIVEN a recorded run and gnuplot on PATH
// WHEN rigd draws the report's figures
// THEN dwell_fits.png and table_angles.png exist, are real PNGs of some
//      size, and the report lines name them
TEST(ReportFigures, DrawsDwellFitsAndTableAngles) {
  if (!calib::gnuplot_available()) GTEST_SKIP() << "gnuplot not on PATH (setup.sh installs it)";
  const fs::path dir = make_temp_dir("report-fig");
  const rig::Run run = read_run(short_run(dir));
  const std::string lines = report_figures(run, dir, "test");
  EXPECT_NE(lines.find("figures/dwell_fits.png: velocity error"), std::string::npos) << lines;
  EXPECT_NE(lines.find("figures/table_angles.png"), std::string::npos) << lines;
  for (const char* name : {"dwell_fits.png", "table_angles.png"}) {
    const fs::path png = dir / "figures" / name;
    ASSERT_TRUE(fs::exists(png)) << lines;
    const std::string bytes = slurp(png);
    EXPECT_EQ(bytes.substr(1, 3), "PNG") << name;
    std::printf("report figure %s: %zu bytes\n", name, bytes.size());
    // 16 panels of points and fits / three angle traces: far more than an
    // empty frame (an empty 1800x1400 plot is ~20 kB).
    EXPECT_GT(bytes.size(), 30000u) << name;
    // The script beside it holds the data: one point per dwell second per axis.
    const std::string gp = slurp(fs::path(png).replace_extension(".gp"));
    EXPECT_GT(std::count(gp.begin(), gp.end(), '\n'), 16 * 3 * 2 * 9) << name;
  }
  fs::remove_all(dir);
}

// GIVEN no gnuplot on PATH WHEN the figures are asked for THEN no throw,
// no PNG, and a note for report.txt saying why and what to install
TEST(ReportFigures, WithoutGnuplotTheReportGetsANote) {
  const fs::path dir = make_temp_dir("report-nofig");
  const rig::Run run = read_run(short_run(dir));
  const char* old = std::getenv("PATH");
  const std::string saved = old ? old : "";
  ::setenv("PATH", (dir / "empty-bin").c_str(), 1);
  const std::string lines = report_figures(run, dir, "test");
  ::setenv("PATH", saved.c_str(), 1);
  EXPECT_NE(lines.find("figures: not drawn: gnuplot not found on PATH"), std::string::npos)
      << lines;
  EXPECT_NE(lines.find("gnuplot-nox"), std::string::npos) << lines;
  EXPECT_FALSE(fs::exists(dir / "figures" / "dwell_fits.png"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace rig::daemon::test
