// rigcal design end to end: a plan file that loads as it is and fits the
// budget, the same file for the same seed, the table's limits kept, and bad
// input refused with exit 2 and one line saying what and by how much.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include "rig/calib/nominal_trajectory.h"
#include "rig/calib/plan_design.h"
#include "rig/proto/plan.h"
#include "rig/studies/scenario_rig.h"
#include "study_test_util.h"

namespace rig {
namespace {

using study_test::fresh_dir;
using study_test::rigcal;

std::string slurp(const std::filesystem::path& f) {
  std::ifstream in(f);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

double plan_duration_s(const Plan& p) {
  const sim::Scenario s = sim::paper_scenario();
  return NominalTrajectory(p, s.timing, studies::scenario_nominal_rig(s)).end_s();
}

TEST(DesignCli, WritesAPlanThatLoadsAndFitsTheBudgetTheSameForTheSameSeed) {
  // GIVEN a 20-min budget WHEN rigcal design runs twice with seed 5 (a short search)
  // THEN exit 0, progress on stderr, the predicted sigma table on stdout, and
  //      the same plan file both times, which read_plan_file loads and whose
  //      nominal run lasts at most 20 min
  const auto dir = fresh_dir("design_cli");
  // b on one thread: the result does not depend on the threads either.
  for (const char* out : {"a.toml", "b.toml"})
    ASSERT_EQ(rigcal("design --budget 20min --seed 5 --iterations 15 --threads " +
                         std::string(out[0] == 'a' ? "2" : "1") + " -o " + (dir / out).string(),
                     dir / (std::string(out) + ".log")),
              0)
        << slurp(dir / (std::string(out) + ".log"));
  EXPECT_EQ(slurp(dir / "a.toml"), slurp(dir / "b.toml"));
  const std::string log = slurp(dir / "a.toml.log");
  EXPECT_NE(log.find("design: 8 turns:"), std::string::npos) << log;
  EXPECT_NE(log.find("worst sigma/target"), std::string::npos) << log;
  EXPECT_NE(log.find("Bgz"), std::string::npos) << log;
  const Plan p = read_plan_file(dir / "a.toml");
  EXPECT_GE(p.step_count(), 7);
  EXPECT_LE(plan_duration_s(p), 1200.0 + 1e-6);
  EXPECT_GT(plan_duration_s(p), 1200.0 - 1.0);
}

TEST(PlanDesign, DOptimalObjectiveIsTheLogDetOfTheWrittenPlansPrediction) {
  // GIVEN the paper rig and noise, targets = the paper plan's slope sigma
  // WHEN a 15-min d-optimal slope-method design runs (a short search)
  // THEN the plan fits the budget and the table, is observable, and its
  //      objective is the log det of its predicted normalised covariance,
  //      below that of the structured start alone (the search improves)
  const sim::Scenario s = sim::paper_scenario();
  DesignTable table;
  table.rig = studies::scenario_nominal_rig(s);
  DesignOptions opt;
  opt.budget_s = 900;
  opt.objective = DesignObjective::d_optimal;
  opt.q = studies::scenario_noise_densities(s);
  opt.threads = 1;
  opt.iterations = 10;
  opt.targets =
      predict_systematic(NominalTrajectory(equal_interval_plan(), PlanTiming{}, table.rig), opt.q)
          .sigma;
  const DesignResult r = design_plan(table, opt);
  EXPECT_TRUE(r.covariance.observable());
  EXPECT_TRUE(plan_fits_table(r.plan, table));
  EXPECT_LE(r.covariance.duration_s, 900 + 1e-6);
  EXPECT_NEAR(r.objective, design_log_det(r.covariance, opt.targets), 1e-9);
  EXPECT_NEAR(r.geometric_normalised, std::exp(r.objective / 42.0), 1e-9);
  DesignOptions none = opt;
  none.iterations = 0;
  EXPECT_LE(r.objective, design_plan(table, none).objective);
}

TEST(DesignCli, KeepsTheTablesLimits) {
  // GIVEN a table file: inner may not move, outer has a 200-deg cable wrap
  //       and 5 deg/s WHEN a 30-min Kalman design runs
  // THEN the plan turns only outer and middle, outer never beyond 200 deg,
  //      never faster than 5 deg/s
  const auto dir = fresh_dir("design_table");
  std::ofstream(dir / "table.toml")
      << "[outer]\nmax_rate_dps = 5\ncable_wrap_deg = 200\n[inner]\nmoves = false\n";
  ASSERT_EQ(rigcal("design --budget 30min --method kalman --iterations 10 --table " +
                       (dir / "table.toml").string() + " -o " + (dir / "p.toml").string(),
                   dir / "log.txt"),
            0)
      << slurp(dir / "log.txt");
  const Plan p = read_plan_file(dir / "p.toml");
  DesignTable t;
  t.moves = {true, true, false};
  t.cable_wrap_rad[base::Axis::outer] = 200 * kDeg;
  t.rig.axes[base::Axis::outer].max_rate_radps = 5 * kDeg;
  EXPECT_TRUE(plan_fits_table(p, t));
  for (const auto& pos : p.positions)
    for (const auto& r : pos.rotations) {
      EXPECT_NE(r.axis, base::Axis::inner);
      if (r.axis == base::Axis::outer) {
        EXPECT_LE(r.rate_radps, 5 * kDeg * (1 + 1e-12));
      }
    }
}

TEST(DesignCli, DesignsForLeverArmsAndTgaWithTheKalmanMethod) {
  // GIVEN navgrade-extended and the set core+Ka2+lever+tGA WHEN a short
  //       20-min Kalman design runs
  // THEN exit 0, a plan file that loads, and the predicted sigma table
  //      lists the lever arms and tGA
  const auto dir = fresh_dir("design_lever");
  ASSERT_EQ(rigcal("design --budget 20min --method kalman --terms core+Ka2+lever+tGA "
                   "--iterations 3 --scenario " RIG_SOURCE_DIR
                   "/sim/scenarios/navgrade-extended.toml -o " +
                       (dir / "p.toml").string(),
                   dir / "log.txt"),
            0)
      << slurp(dir / "log.txt");
  EXPECT_FALSE(read_plan_file(dir / "p.toml").positions.empty());
  const std::string log = slurp(dir / "log.txt");
  for (const char* term : {"\nLyx ", "\nLzz ", "\ntGA ", "\nKa2z "})
    EXPECT_NE(log.find(term), std::string::npos) << term << "\n" << log;
}

TEST(DesignCli, BadInputIsOneLineAndExit2) {
  // GIVEN bad inputs WHEN rigcal design runs THEN exit 2, a message naming
  //       what is wrong and by how much, and no plan file
  const auto dir = fresh_dir("design_bad");
  std::ofstream(dir / "targets.toml") << "Bax = 0.5\nBqx = 1\n";
  std::ofstream(dir / "ka2.toml") << "Ka2x = 1\n";
  std::ofstream(dir / "contra.toml") << "[middle]\nmoves = false\nmax_rate_dps = 10\n";
  std::ofstream(dir / "wrap.toml") << "[outer]\ncable_wrap_deg = 60\n";
  std::ofstream(dir / "one.toml") << "[middle]\nmoves = false\n[inner]\nmoves = false\n";
  struct Case {
    std::string args, expect;
  } cases[] = {
      {"--budget 20", "'20' has no unit"},
      {"--budget 20parsecs", "unknown unit 'parsecs'"},
      {"--budget 1min", "too short for any observable plan: the shortest found takes"},
      {"--budget 20min --targets " + (dir / "targets.toml").string(), "Bqx is not a term"},
      {"--budget 20min --targets " + (dir / "ka2.toml").string(),
       "Ka2x is not in the term set core"},
      {"--budget 20min --table " + (dir / "contra.toml").string(), "contradicts moves = false"},
      {"--budget 20min --table " + (dir / "wrap.toml").string(),
       "cable_wrap_deg = 60 is 30 deg short"},
      {"--budget 20min --table " + (dir / "one.toml").string(), "only outer may move"},
      {"--budget 20min --terms core+lever", "use --method kalman"},
      {"--budget 20min --terms core+tGA", "tGA"},
      {"--budget 20min --objective best", "unknown objective 'best'"},
  };
  for (const Case& c : cases) {
    std::filesystem::remove(dir / "p.toml");
    EXPECT_EQ(rigcal("design --iterations 5 " + c.args + " -o " + (dir / "p.toml").string(),
                     dir / "log.txt"),
              2)
        << c.args;
    const std::string log = slurp(dir / "log.txt");
    EXPECT_NE(log.find(c.expect), std::string::npos) << c.args << ": " << log;
    EXPECT_NE(log.find("error:"), std::string::npos) << log;
    EXPECT_FALSE(std::filesystem::exists(dir / "p.toml")) << c.args;
  }
}

}  // namespace
}  // namespace rig
