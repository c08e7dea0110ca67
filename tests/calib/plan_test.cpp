// The equal-interval plan (paper Eq. 13-15, Table 1) and plan files.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "rig/proto/plan.h"
#include "rig/proto/run_format.h"

namespace rig {
namespace {

using base::Axis;

double deg(double rad) {
  return rad / kDeg;
}

TEST(Plan, EqualIntervalAnglesAreTable1) {
  // GIVEN the regular tetrahedron WHEN the plan is computed THEN it is Table 1
  const auto s = equal_interval_angles();
  const double alpha[4] = {215.2644, 144.7356, 215.2644, 144.7356};
  const double beta[4] = {225, 315, 45, 135};
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(deg(s[i].alpha_rad), alpha[i], 1e-4) << i;
    EXPECT_NEAR(deg(s[i].beta_rad), beta[i], 1e-4) << i;
  }
}

TEST(Plan, EqualIntervalAnglesMatchTheReferenceFile) {
  std::ifstream in(std::string(RIG_TEST_DATA_DIR) + "/paper-results.json");
  ASSERT_TRUE(in);
  const auto j = nlohmann::json::parse(in);
  const auto s = equal_interval_angles();
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(deg(s[i].alpha_rad), j["table1_plan"]["alpha_deg"][i].get<double>(), 1e-4);
    EXPECT_NEAR(deg(s[i].beta_rad), j["table1_plan"]["beta_deg"][i].get<double>(), 1e-4);
  }
}

TEST(Plan, BothSolutionsOfEq13HitTheVertexAndEq15IsReproduced) {
  for (const Vec3& m : tetrahedron_vertices()) {
    for (const MiddleInner& s : solve_eq13(m)) {
      const Vec3 got = (Rz(s.alpha_rad) * Ry(s.beta_rad)).transpose() * Vec3(1, 0, 0);
      EXPECT_LT((got - m).norm(), 1e-14);
    }
  }
  // Eq. (15): vertex (1, -1, -1)/sqrt(3) -> (beta 315, alpha 35.2644) or (135, 144.7356).
  const auto sol = solve_eq13(tetrahedron_vertices()[3]);
  EXPECT_NEAR(deg(sol[0].beta_rad), 315.0, 1e-9);
  EXPECT_NEAR(deg(sol[0].alpha_rad), 35.2644, 1e-4);
  EXPECT_NEAR(deg(sol[1].beta_rad), 135.0, 1e-9);
  EXPECT_NEAR(deg(sol[1].alpha_rad), 144.7356, 1e-4);
}

TEST(Plan, PreRotationSpecificForcesAreDistinctAndSumToZero) {
  Vec3 sum = Vec3::Zero();
  const auto s = equal_interval_angles();
  for (int i = 0; i < 4; ++i) {
    const Vec3 f = (Rz(s[i].alpha_rad) * Ry(s[i].beta_rad)).transpose() * Vec3(0, 0, 1);
    EXPECT_LT((f - Vec3(-std::sin(s[i].beta_rad), 0, std::cos(s[i].beta_rad))).norm(), 1e-14);
    sum += f;
    for (int j = 0; j < i; ++j) {
      const Vec3 g = (Rz(s[j].alpha_rad) * Ry(s[j].beta_rad)).transpose() * Vec3(0, 0, 1);
      EXPECT_GT((f - g).norm(), 1.0);
    }
  }
  EXPECT_LT(sum.norm(), 1e-14);
}

TEST(Plan, EqualIntervalPlanHas16OuterQuarterTurns) {
  const Plan p = equal_interval_plan();
  ASSERT_EQ(p.positions.size(), 4u);
  EXPECT_EQ(p.step_count(), 16);
  for (const auto& pos : p.positions) {
    EXPECT_EQ(*pos.angle_rad[Axis::outer], 0.0);
    for (const auto& r : pos.rotations) {
      EXPECT_EQ(r.axis, Axis::outer);
      EXPECT_DOUBLE_EQ(r.angle_rad, 90 * kDeg);
    }
  }
}

TEST(PlanFile, ReadsPositionsRotationsAndRepeats) {
  const Plan p = parse_plan_text(R"(
name = "two positions"
[[position]]
middle_deg = 90
inner_deg = -45
  [[position.rotation]]
  axis = "outer"
  angle_deg = 90
  repeat = 4
[[position]]
outer_deg = 10
  [[position.rotation]]
  axis = "inner"
  angle_deg = -180
  rate_dps = 2.5
  accel_dps2 = 1
)",
                                 "test.toml");
  EXPECT_EQ(p.name, "two positions");
  ASSERT_EQ(p.positions.size(), 2u);
  EXPECT_FALSE(p.positions[0].angle_rad[Axis::outer].has_value());
  EXPECT_DOUBLE_EQ(*p.positions[0].angle_rad[Axis::middle], 90 * kDeg);
  EXPECT_EQ(p.positions[0].rotations.size(), 4u);
  EXPECT_EQ(p.positions[1].rotations[0].axis, Axis::inner);
  EXPECT_DOUBLE_EQ(p.positions[1].rotations[0].angle_rad, -180 * kDeg);
  EXPECT_DOUBLE_EQ(p.positions[1].rotations[0].rate_radps, 2.5 * kDeg);
  EXPECT_EQ(p.step_count(), 5);
}

TEST(PlanFile, BadInputNamesTheFileAndKey) {
  auto msg = [](const std::string& text) {
    try {
      parse_plan_text(text, "my-plan.toml");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(msg("[[position]]\nmidle_deg = 3\n").find("my-plan.toml:2: position[1].midle_deg"),
            std::string::npos);
  EXPECT_NE(msg("[[position]]\n[[position.rotation]]\naxis = \"x\"\nangle_deg = 9\n").find("axis"),
            std::string::npos);
  EXPECT_NE(
      msg("[[position]]\n[[position.rotation]]\nangle_deg = 9\nrate_dps = -1\n").find("rate_dps"),
      std::string::npos);
  EXPECT_NE(msg("name = 3\n").find("name must be a string"), std::string::npos);
  EXPECT_NE(msg("[[position]]\nmiddle_deg = \n").find("my-plan.toml:2"), std::string::npos);
  EXPECT_NE(msg("").find("no [[position]]"), std::string::npos);
}

// GIVEN a plan file with every timing key (issue 15/17: per-step windows,
//       rates and a static window)
// WHEN it is parsed
// THEN each key lands in the Plan (SI), absent keys stay absent, and repeat
//      copies the rotation's dwell to every repetition
TEST(PlanFile, ReadsTheTimingKeysAndStaticWindows) {
  const Plan p = parse_plan_text(R"(
name = "timed"
align_s = 40
dwell_s = 50
settle_s = 2
rate_dps = 4
accel_dps2 = 8
[[position]]
outer_deg = 0
static_s = 3600
align_s = 30
  [[position.rotation]]
  angle_deg = 90
  dwell_s = 12
  repeat = 2
  [[position.rotation]]
  angle_deg = -90
[[position]]
middle_deg = 90
static_s = 600
)",
                                 "timed.toml");
  EXPECT_EQ(p.defaults.align_s, 40.0);
  EXPECT_EQ(p.defaults.dwell_s, 50.0);
  EXPECT_EQ(p.defaults.settle_s, 2.0);
  EXPECT_DOUBLE_EQ(*p.defaults.rate_radps, 4 * kDeg);
  EXPECT_DOUBLE_EQ(*p.defaults.accel_radps2, 8 * kDeg);
  ASSERT_EQ(p.positions.size(), 2u);
  EXPECT_EQ(p.positions[0].static_s, 3600.0);
  EXPECT_EQ(p.positions[0].align_s, 30.0);
  ASSERT_EQ(p.positions[0].rotations.size(), 3u);
  EXPECT_EQ(p.positions[0].rotations[0].dwell_s, 12.0);
  EXPECT_EQ(p.positions[0].rotations[1].dwell_s, 12.0);
  EXPECT_FALSE(p.positions[0].rotations[2].dwell_s.has_value());
  EXPECT_EQ(p.positions[1].static_s, 600.0);  // a static window and no rotations
  EXPECT_FALSE(p.positions[1].align_s.has_value());
  EXPECT_TRUE(p.positions[1].rotations.empty());
  EXPECT_EQ(p.step_count(), 3);
}

// GIVEN bad values of the new keys
// WHEN parsed
// THEN each error names file:line: key and the range
TEST(PlanFile, BadTimingKeysNameTheFileLineAndKey) {
  auto msg = [](const std::string& text) {
    try {
      parse_plan_text(text, "t.toml");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string rot = "[[position]]\n[[position.rotation]]\nangle_deg = 90\n";
  struct Case {
    std::string text, expect;
  };
  const std::vector<Case> cases = {
      {"dwell_s = 0\n" + rot, "t.toml:1: dwell_s = 0 is out of range; use a value in (0, 86400]"},
      {"align_s = 1e9\n" + rot, "t.toml:1: align_s = 1e+09 is out of range"},
      {"settle_s = -1\n" + rot,
       "t.toml:1: settle_s = -1 is out of range; use a value in [0, 86400]"},
      {"rate_dps = 0.0001\n" + rot, "t.toml:1: rate_dps = 0.0001 is out of range"},
      {"accel_dps2 = \"fast\"\n" + rot, "t.toml:1: accel_dps2 must be a number"},
      {"[[position]]\nstatic_s = 90000\n[[position.rotation]]\nangle_deg = 90\n",
       "t.toml:2: position[1].static_s = 90000 is out of range"},
      {"[[position]]\nstatic_s = -5\n[[position.rotation]]\nangle_deg = 90\n",
       "t.toml:2: position[1].static_s = -5 is out of range"},
      {rot + "dwell_s = 0\n", "t.toml:4: position[1].rotation[1].dwell_s = 0 is out of range"},
      {rot + "[[position]]\nstatic_s = 10\nalign_s = 5\n",
       "t.toml:6: position[2].align_s is given but the position has no rotations"},
      {"[[position]]\nstatic_s = 10\n", "the plan has no rotations"},
      {rot + "static_s = 10\n", "t.toml:4: position[1].rotation[1].static_s is not a known key"},
  };
  for (const auto& c : cases)
    EXPECT_NE(msg(c.text).find(c.expect), std::string::npos) << c.text << "\n-> " << msg(c.text);
}

// GIVEN the equal-interval plan and the plan files shipped before the timing
//       keys (sim/scenarios/static-2h-plan.toml and a small one)
// WHEN parsed and resolved against a runner's defaults
// THEN the Plan has no timing of its own and every window, rate and
//      acceleration is the runner's (a rotation's own rate still wins): the
//      timing they ran with before
TEST(PlanFile, OldPlansRunWithTheRunnersTiming) {
  PlanTiming runner;
  runner.align_s = 20;
  runner.dwell_s = 25;
  runner.rate_radps = 10 * kDeg;
  runner.accel_radps2 = 7 * kDeg;
  runner.settle_s = 0.5;
  std::vector<Plan> plans = {
      equal_interval_plan(),
      read_plan_file(std::string(RIG_TEST_DATA_DIR) + "/../../sim/scenarios/static-2h-plan.toml"),
      parse_plan_text("[[position]]\nouter_deg = 0\n  [[position.rotation]]\n  angle_deg = 90\n"
                      "  rate_dps = 2\n  repeat = 2\n",
                      "old.toml")};
  for (const Plan& plan : plans) {
    EXPECT_EQ(plan.defaults, PlanDefaults{}) << plan.name;
    const TimedPlan t = timed_plan(plan, runner);
    EXPECT_EQ(t.timing, runner) << plan.name;
    EXPECT_FALSE(t.has_static_windows());
    ASSERT_EQ(t.positions.size(), plan.positions.size());
    EXPECT_EQ(t.step_count(), plan.step_count());
    for (size_t i = 0; i < plan.positions.size(); ++i) {
      const PlanPosition& p = plan.positions[i];
      EXPECT_EQ(p.static_s, 0.0);
      EXPECT_EQ(t.positions[i].align_s, runner.align_s);
      EXPECT_EQ(t.positions[i].static_s, 0.0);
      EXPECT_EQ(t.positions[i].angle_rad, p.angle_rad);
      for (size_t k = 0; k < p.rotations.size(); ++k) {
        const PlanRotation& r = p.rotations[k];
        const TimedRotation& tr = t.positions[i].rotations[k];
        EXPECT_FALSE(r.dwell_s.has_value());
        EXPECT_EQ(tr.axis, r.axis);
        EXPECT_EQ(tr.angle_rad, r.angle_rad);
        EXPECT_EQ(tr.rate_radps, r.rate_radps > 0 ? r.rate_radps : runner.rate_radps);
        EXPECT_EQ(tr.accel_radps2, runner.accel_radps2);
        EXPECT_EQ(tr.dwell_s, runner.dwell_s);
      }
    }
  }
}

// GIVEN a plan with values at every level and a runner's defaults
// WHEN resolved
// THEN a rotation's or position's own value wins, then the plan's top level,
//      then the runner's
TEST(PlanFile, PlanValuesWinOverTheRunnersDefaults) {
  const Plan p = parse_plan_text(R"(
dwell_s = 50
rate_dps = 4
settle_s = 2
[[position]]
static_s = 100
  [[position.rotation]]
  angle_deg = 90
  dwell_s = 12
  accel_dps2 = 3
  [[position.rotation]]
  angle_deg = 90
[[position]]
align_s = 30
  [[position.rotation]]
  angle_deg = 90
  rate_dps = 6
)",
                                 "levels.toml");
  PlanTiming runner;  // align 300, dwell 300, 1 deg/s, 5 deg/s^2, settle 1
  const TimedPlan t = timed_plan(p, runner);
  EXPECT_EQ(t.timing.align_s, 300.0);  // runner
  EXPECT_EQ(t.timing.dwell_s, 50.0);   // plan
  EXPECT_DOUBLE_EQ(t.timing.rate_radps, 4 * kDeg);
  EXPECT_EQ(t.timing.settle_s, 2.0);
  EXPECT_DOUBLE_EQ(t.timing.accel_radps2, runner.accel_radps2);
  ASSERT_EQ(t.positions.size(), 2u);
  EXPECT_EQ(t.positions[0].static_s, 100.0);
  EXPECT_EQ(t.positions[0].align_s, 300.0);
  EXPECT_EQ(t.positions[1].align_s, 30.0);
  const auto& r = t.positions[0].rotations;
  EXPECT_EQ(r[0].dwell_s, 12.0);
  EXPECT_DOUBLE_EQ(r[0].accel_radps2, 3 * kDeg);
  EXPECT_DOUBLE_EQ(r[0].rate_radps, 4 * kDeg);
  EXPECT_EQ(r[1].dwell_s, 50.0);
  EXPECT_DOUBLE_EQ(r[1].accel_radps2, 5 * kDeg);
  EXPECT_DOUBLE_EQ(t.positions[1].rotations[0].rate_radps, 6 * kDeg);
  EXPECT_TRUE(t.has_static_windows());
}

}  // namespace
}  // namespace rig
