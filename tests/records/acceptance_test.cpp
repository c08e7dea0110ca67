// Acceptance limits: the file format (bad input names file:line and the
// key, rigcal exits 2), PASS when |estimate| + k sigma <= limit, the
// rig-acceptance/1 document.
#include <gtest/gtest.h>

#include "../calib/test_util.h"
#include "rig/records/acceptance.h"

namespace rig::records {
namespace {

std::string error_of(const std::string& text) {
  return rig::test::input_error_of([&] { parse_acceptance_text(text, "IMU-X100.toml"); });
}

// GIVEN acceptance files with a mistake on one line
// THEN each is refused naming IMU-X100.toml, the line and the key
TEST(Acceptance, AMalformedFileNamesFileLineAndKey) {
  EXPECT_EQ(error_of("[acceptance]\nk = 2\ndKax = \"big\"\n"),
            "IMU-X100.toml:3: [acceptance] dKax must be a number, not a string");
  EXPECT_NE(error_of("[acceptance]\n\ndKxx = 300\n")
                .find("IMU-X100.toml:3: [acceptance] dKxx is "
                      "not a known key"),
            std::string::npos);
  EXPECT_NE(error_of("[acceptance]\nBgx = -1\n")
                .find("IMU-X100.toml:2: [acceptance] Bgx = -1 must be > 0"),
            std::string::npos);
  EXPECT_NE(error_of("[acceptance]\nk = 0\nBgx = 1\n")
                .find("IMU-X100.toml:2: [acceptance] k = 0 is out of range"),
            std::string::npos);
  EXPECT_NE(error_of("[acceptance]\nBgx = 1\n[other]\n")
                .find("IMU-X100.toml:3: other is not a known key"),
            std::string::npos)
      << error_of("[acceptance]\nBgx = 1\n[other]\n");
  EXPECT_NE(error_of("dKax = 1\n").find("no [acceptance] table"), std::string::npos);
  EXPECT_NE(error_of("[acceptance]\nk = 3\n").find("sets no limit"), std::string::npos);
  EXPECT_NE(error_of("[acceptance\n").find("IMU-X100.toml:1:"), std::string::npos);
}

// GIVEN limits on two terms and a noise figure, k = 2
// WHEN estimates at, just inside and just outside |estimate| + 2 sigma = limit
// THEN pass exactly when within, the margin is limit - (|est| + 2 sigma), one
//      failing term fails the whole
TEST(Acceptance, PassWhenEstimatePlusKSigmaIsWithinTheLimit) {
  const AcceptanceLimits lim =
      parse_acceptance_text("[acceptance]\ndKax = 300\nBgz = 0.05\narw = 0.01\n", "a.toml");
  EXPECT_EQ(lim.k, 2.0);
  ParamVec v = ParamVec::Zero(), s = ParamVec::Zero();
  v[dKax] = -280 * kPpm;  // |-280| + 2 * 9 = 298 <= 300
  s[dKax] = 9 * kPpm;
  v[Bgz] = 0.04 * kDegPerHour;  // 0.04 + 2 * 0.006 = 0.052 > 0.05
  s[Bgz] = 0.006 * kDegPerHour;
  std::vector<NoiseFigure> noise;
  for (int a = 0; a < 3; ++a)
    noise.push_back({"arw", a, 0.005 * kDeg / 60.0, std::nullopt, "solver", {}, {}});
  const Acceptance acc = evaluate_acceptance(lim, v, s, noise);
  ASSERT_EQ(acc.terms.size(), 5u);  // dKax, Bgz, arw_x/y/z
  EXPECT_EQ(acc.terms[0].name, "dKax");
  EXPECT_TRUE(acc.terms[0].pass);
  EXPECT_NEAR(acc.terms[0].margin, 2.0, 1e-9);
  EXPECT_EQ(acc.terms[1].name, "Bgz");
  EXPECT_FALSE(acc.terms[1].pass);
  EXPECT_NEAR(acc.terms[1].margin, -0.002, 1e-12);
  EXPECT_EQ(acc.terms[2].name, "arw_x");
  EXPECT_NEAR(*acc.terms[2].estimate, 0.005, 1e-12);
  EXPECT_TRUE(acc.terms[2].pass);
  EXPECT_FALSE(acc.pass);
  const auto j = acceptance_json(acc);
  EXPECT_EQ(j["format"], "rig-acceptance/1");
  EXPECT_EQ(j["verdict"], "FAIL");
  EXPECT_EQ(j["terms"][1]["unit"], "deg/h");
  EXPECT_EQ(j["terms"][1]["pass"], false);
  const std::string text = acceptance_text(j);
  EXPECT_NE(text.find("verdict: FAIL (1 of 5 terms fail)"), std::string::npos) << text;
  EXPECT_NE(text.find("Bgz"), std::string::npos);

  v[Bgz] = 0.03 * kDegPerHour;  // 0.03 + 0.012 = 0.042 <= 0.05
  const Acceptance ok = evaluate_acceptance(lim, v, s, noise);
  EXPECT_TRUE(ok.pass);
  EXPECT_EQ(acceptance_json(ok)["verdict"], "PASS");
}

// GIVEN k = 3 and a noise figure limit with the figure not measured
// THEN k is applied and the unmeasured figure fails (never a silent PASS)
TEST(Acceptance, KIsConfigurableAndAnUnmeasuredFigureFails) {
  const AcceptanceLimits lim =
      parse_acceptance_text("[acceptance]\nk = 3\ndKax = 300\nvrw = 50\n", "a.toml");
  ParamVec v = ParamVec::Zero(), s = ParamVec::Zero();
  v[dKax] = 280 * kPpm;
  s[dKax] = 9 * kPpm;  // 280 + 27 > 300
  const Acceptance acc = evaluate_acceptance(lim, v, s, {});
  EXPECT_FALSE(acc.terms[0].pass);
  EXPECT_NEAR(acc.terms[0].margin, -7.0, 1e-9);
  EXPECT_EQ(acc.terms[1].name, "vrw_x");
  EXPECT_FALSE(acc.terms[1].estimate.has_value());
  EXPECT_FALSE(acc.terms[1].pass);
  EXPECT_TRUE(acceptance_json(acc)["terms"][1]["estimate"].is_null());
}

// GIVEN arw and vrw limits, the solver's density figures and, for arw, the
//       Allan deviation's (listed after the solver's, as make_record does)
// WHEN evaluated
// THEN arw uses the Allan figure and its interval, vrw the solver's, and
//      the document and the table say which (issue 17)
TEST(Acceptance, NoiseLimitsUseTheAllanFigureWhenTheRunHasOne) {
  const AcceptanceLimits lim =
      parse_acceptance_text("[acceptance]\narw = 0.01\nvrw = 50\n", "a.toml");
  std::vector<NoiseFigure> noise;
  for (int a = 0; a < 3; ++a) {
    noise.push_back({"arw", a, 0.005 * kDeg / 60.0, std::nullopt, "solver", {}, {}});
    noise.push_back({"vrw", a, 20 * kMicroG, std::nullopt, "solver", {}, {}});
  }
  for (int a = 0; a < 3; ++a)
    noise.push_back({"arw", a, 0.004 * kDeg / 60.0, 0.001 * kDeg / 60.0, "allan", {}, {}});
  const Acceptance acc = evaluate_acceptance(lim, ParamVec::Zero(), ParamVec::Zero(), noise);
  ASSERT_EQ(acc.terms.size(), 6u);  // arw_x/y/z, vrw_x/y/z
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(*acc.terms[a].estimate, 0.004, 1e-12) << a;
    EXPECT_NEAR(*acc.terms[a].sigma, 0.001, 1e-12) << a;
    EXPECT_EQ(acc.terms[a].figure_source, "allan");
    EXPECT_NEAR(*acc.terms[3 + a].estimate, 20.0, 1e-9) << a;
    EXPECT_EQ(acc.terms[3 + a].figure_source, "solver");
  }
  const auto j = acceptance_json(acc);
  EXPECT_EQ(j["terms"][0]["source"], "allan");
  EXPECT_EQ(j["terms"][3]["source"], "solver");
  const std::string text = acceptance_text(j);
  EXPECT_NE(text.find("PASS (allan)"), std::string::npos) << text;
  EXPECT_NE(text.find("PASS (solver)"), std::string::npos) << text;
}

}  // namespace
}  // namespace rig::records
