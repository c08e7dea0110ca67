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

}  // namespace
}  // namespace rig
