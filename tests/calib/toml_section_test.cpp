// The one strict TOML reader (calib/toml_section.h): every value error is an
// InputError naming file:line and key, never a library exception.
#include <gtest/gtest.h>

#include "rig/calib/toml_section.h"
#include "test_util.h"

using namespace rig;
using rig::calib::detail::parse_toml;
using rig::calib::detail::TomlSection;

namespace {
std::string error_of(const std::function<void()>& f) {
  return rig::test::input_error_of(f);
}
}  // namespace

TEST(TomlSection, IntegerBeyondDoublePrecisionNamesFileLineAndKey) {
  // GIVEN an integer a double cannot hold exactly (2^53 + 1), and one out of range
  const toml::table t =
      parse_toml("x = 1\ndwell_s = 9007199254740993\nalign_s = 100000\n", "cfg.toml");
  TomlSection s(t, "cfg.toml", "plan");
  // THEN each is an InputError naming file:line and key (not "bad optional access")
  std::string e = error_of([&] { s.number("dwell_s"); });
  EXPECT_NE(e.find("cfg.toml:2: plan.dwell_s = 9007199254740993 is too large a number"),
            std::string::npos)
      << e;
  e = error_of([&] { s.number_in("align_s", 0, 86400, "s"); });
  EXPECT_NE(
      e.find("cfg.toml:3: plan.align_s = 100000 is out of range; use a value in [0, 86400] s"),
      std::string::npos)
      << e;
  EXPECT_EQ(s.number_in("x", 0, 2).value(), 1.0);
}

TEST(TomlSection, NonFiniteAndWrongTypesNameTheKey) {
  const toml::table t = parse_toml("a = inf\nb = nan\nc = \"x\"\nd = 1979-05-27\n", "f.toml");
  TomlSection s(t, "f.toml", "");
  EXPECT_NE(error_of([&] { s.number("a"); }).find("f.toml:1: a must be a finite number"),
            std::string::npos);
  EXPECT_NE(error_of([&] { s.number("b"); }).find("f.toml:2: b must be a finite number"),
            std::string::npos);
  EXPECT_NE(error_of([&] { s.number("c"); }).find("f.toml:3: c must be a number, not a string"),
            std::string::npos);
  EXPECT_NE(error_of([&] { s.number("d"); }).find("f.toml:4: d must be a number"),
            std::string::npos);
}
