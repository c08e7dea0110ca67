// rigcal design's input files (rig/calib/design_files.h) and the plan file
// writer (plan_file_text): values converted to SI, strict refusals naming the
// file, line and key, and plans that read back as written.
#include "rig/calib/design_files.h"

#include <gtest/gtest.h>

#include <functional>

#include "rig/base/input_error.h"
#include "rig/base/term_set.h"
#include "rig/proto/plan.h"

using namespace rig;

namespace {
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(DesignFiles, BudgetTakesSecondsMinutesAndHours) {
  EXPECT_DOUBLE_EQ(parse_budget("1200s"), 1200.0);
  EXPECT_DOUBLE_EQ(parse_budget("20min"), 1200.0);
  EXPECT_DOUBLE_EQ(parse_budget("1.5h"), 5400.0);
  EXPECT_NE(error_of([] { parse_budget("20"); }).find("'20' has no unit"), std::string::npos);
  EXPECT_NE(error_of([] { parse_budget("20 min"); }).find("unknown unit ' min'"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_budget("-5min"); }).find("out of range"), std::string::npos);
  EXPECT_NE(error_of([] { parse_budget("8000h"); }).find("out of range"), std::string::npos);
  EXPECT_NE(error_of([] { parse_budget("nanmin"); }).find("out of range"), std::string::npos);
  EXPECT_NE(error_of([] { parse_budget("min"); }).find("not a duration"), std::string::npos);
}

TEST(DesignFiles, TableFileGivesLimitsInSiAndRefusesContradictions) {
  const TableFile t = parse_table_text(
      "settle_s = 2\n[outer]\nmax_rate_dps = 20\nmax_accel_dps2 = 10\ncable_wrap_deg = 720\n"
      "[inner]\nmoves = false\n",
      "t.toml");
  EXPECT_EQ(t.settle_s, 2.0);
  EXPECT_NEAR(*t.axes[base::Axis::outer].max_rate_radps, 20 * kDeg, 1e-15);
  EXPECT_NEAR(*t.axes[base::Axis::outer].max_accel_radps2, 10 * kDeg, 1e-15);
  EXPECT_NEAR(*t.axes[base::Axis::outer].cable_wrap_rad, 720 * kDeg, 1e-12);
  EXPECT_TRUE(t.axes[base::Axis::middle].moves);
  EXPECT_FALSE(t.axes[base::Axis::middle].max_rate_radps);
  EXPECT_FALSE(t.axes[base::Axis::inner].moves);
  EXPECT_EQ(t.moving_axes(), 2);
  EXPECT_EQ(
      error_of([] { parse_table_text("[inner]\nmoves = false\nmax_rate_dps = 3\n", "t.toml"); }),
      "t.toml:3: inner.max_rate_dps contradicts moves = false (an axis that may not move "
      "has no motion limits); remove one of them");
  EXPECT_NE(error_of([] {
              parse_table_text("[outer]\ncable_wrap_deg = 45\n", "t.toml");
            }).find("t.toml:2: outer.cable_wrap_deg = 45 is 45 deg short of the 90-deg turn"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              parse_table_text("[outer]\nmax_rate_dps = 0\n", "t.toml");
            }).find("t.toml:2: outer.max_rate_dps = 0 is out of range"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              parse_table_text("[outer]\nmax_rate = 3\n", "t.toml");
            }).find("outer.max_rate is not a known key"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              parse_table_text("[upper]\nmoves = true\n", "t.toml");
            }).find("upper is not a known key"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              parse_table_text("[outer]\nmoves = false\n[middle]\nmoves = false\n", "t.toml");
            }).find("only inner may move; the 21 terms need turns about two axes, so allow 1 more"),
            std::string::npos);
}

TEST(DesignFiles, TargetsAreEngineeringUnitsOfKnownTerms) {
  const TargetsFile t = parse_targets_text("Bax = 0.5\ndKgz = 0.8\nBgz = 0.002\nKa2x = 2\n", "x");
  ASSERT_EQ(t.targets.size(), 4u);
  for (const auto& [i, v] : t.targets) {
    if (i == Bax) {
      EXPECT_NEAR(v, 0.5 * kMicroG, 1e-18);
    }
    if (i == dKgz) {
      EXPECT_NEAR(v, 0.8 * kPpm, 1e-18);
    }
    if (i == Bgz) {
      EXPECT_NEAR(v, 0.002 * kDegPerHour, 1e-20);
    }
    if (i == Ka2x) {
      EXPECT_NEAR(v, 2 * kMicroGPerG2, 1e-20);
    }
  }
  EXPECT_NE(error_of([] {
              parse_targets_text("Bax = 0.5\nBqx = 1\n", "t.toml");
            }).find("t.toml:2: Bqx is not a term; use one of dKax, dKay"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_targets_text("Bax = -1\n", "t.toml"); }).find("must be > 0"),
            std::string::npos);
  EXPECT_NE(
      error_of([] { parse_targets_text("Bax = \"1\"\n", "t.toml"); }).find("must be a number"),
      std::string::npos);
  EXPECT_NE(error_of([] { parse_targets_text("", "t.toml"); }).find("no targets"),
            std::string::npos);
}

TEST(DesignFiles, PlanFileTextReadsBackAsTheSamePlan) {
  Plan p = equal_interval_plan();
  p.name = "a \"quoted\" name\\";
  p.defaults.settle_s = 1.5;
  p.defaults.rate_radps = 7 * kDeg;
  p.positions[1].align_s = 12.25;
  p.positions[1].static_s = 30;
  p.positions[2].rotations[1].dwell_s = 7.125;
  p.positions[2].rotations[1].rate_radps = 3.3 * kDeg;
  p.positions[2].rotations[1].accel_radps2 = 4.4 * kDeg;
  p.positions[3].rotations[0].angle_rad = -kPi;
  const Plan q = parse_plan_text(plan_file_text(p, "line one\nline two"), "written.toml");
  EXPECT_EQ(q.name, p.name);
  EXPECT_EQ(q.defaults.settle_s, p.defaults.settle_s);
  EXPECT_NEAR(*q.defaults.rate_radps, *p.defaults.rate_radps, 1e-15);
  ASSERT_EQ(q.positions.size(), p.positions.size());
  for (size_t i = 0; i < p.positions.size(); ++i) {
    const auto &a = p.positions[i], &b = q.positions[i];
    for (int x = 0; x < base::kNumAxes; ++x) {
      ASSERT_EQ(a.angle_rad[x].has_value(), b.angle_rad[x].has_value());
      if (a.angle_rad[x]) {
        EXPECT_NEAR(*a.angle_rad[x], *b.angle_rad[x], 1e-15);
      }
    }
    EXPECT_EQ(a.align_s, b.align_s);
    EXPECT_EQ(a.static_s, b.static_s);
    ASSERT_EQ(a.rotations.size(), b.rotations.size());
    for (size_t k = 0; k < a.rotations.size(); ++k) {
      EXPECT_EQ(a.rotations[k].axis, b.rotations[k].axis);
      EXPECT_NEAR(a.rotations[k].angle_rad, b.rotations[k].angle_rad, 1e-15);
      EXPECT_NEAR(a.rotations[k].rate_radps, b.rotations[k].rate_radps, 1e-15);
      EXPECT_NEAR(a.rotations[k].accel_radps2, b.rotations[k].accel_radps2, 1e-15);
      EXPECT_EQ(a.rotations[k].dwell_s, b.rotations[k].dwell_s);
    }
  }
}
