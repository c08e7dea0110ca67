// The one HOST:PORT parser (rig/base/host_port.h).
#include <gtest/gtest.h>

#include "rig/base/host_port.h"
#include "rig/base/input_error.h"

namespace rig {
namespace {

std::string error_of(std::string_view s, PortZero z = PortZero::refused) {
  try {
    parse_host_port(s, "--tcp", z);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(HostPort, NamesAndAddressesParse) {
  EXPECT_EQ(parse_host_port("127.0.0.1:7700", "x").host, "127.0.0.1");
  EXPECT_EQ(parse_host_port("127.0.0.1:7700", "x").port, 7700);
  EXPECT_EQ(parse_host_port("rig.lab:1", "x").host, "rig.lab");
  EXPECT_EQ(parse_host_port("[::1]:65535", "x").host, "::1");
  EXPECT_EQ(parse_host_port("[::1]:65535", "x").port, 65535);
  EXPECT_EQ(parse_host_port("[fe80::1%eth0]:7", "x").host, "fe80::1%eth0");
  EXPECT_EQ(parse_host_port("127.0.0.1:0", "x", PortZero::any_free).port, 0);
  EXPECT_EQ(to_string(HostPort{"::1", 80}), "[::1]:80");
  EXPECT_EQ(to_string(HostPort{"h", 80}), "h:80");
}

// GIVEN strings the three old parsers each took differently (rigd's took
// "::1:7700" as host ::1, the emulator's took port "" and "+5", transports
// refused [::1])
// WHEN parsed
// THEN each is refused with what is wrong and the form
TEST(HostPort, BadStringsNameTheFault) {
  EXPECT_NE(error_of("::1:7700").find("--tcp \"::1:7700\": an IPv6 address goes in brackets"),
            std::string::npos);
  EXPECT_NE(error_of("host").find("no :PORT after the host"), std::string::npos);
  EXPECT_NE(error_of(":7700").find("the host is empty"), std::string::npos);
  EXPECT_NE(error_of("[]:7700").find("brackets hold an IPv6 address"), std::string::npos);
  EXPECT_NE(error_of("[::1:7700").find("has no ']'"), std::string::npos);
  EXPECT_NE(error_of("[::1]7700").find("no :PORT after the address"), std::string::npos);
  EXPECT_NE(error_of("h:").find("port \"\" is not a number in 1..65535"), std::string::npos);
  EXPECT_NE(error_of("h:+5").find("port \"+5\""), std::string::npos);
  EXPECT_NE(error_of("h:-1").find("port \"-1\""), std::string::npos);
  EXPECT_NE(error_of("h:65536").find("port \"65536\""), std::string::npos);
  EXPECT_NE(error_of("h:0").find("port \"0\" is not a number in 1..65535"), std::string::npos);
  EXPECT_NE(error_of("h:99999999999999999999", PortZero::any_free).find("in 0..65535"),
            std::string::npos);
  EXPECT_NE(error_of("h:x").find("; use HOST:PORT, e.g. 127.0.0.1:7700 or [::1]:7700"),
            std::string::npos);
}

TEST(HostPort, LengthOfALeadingHostPort) {
  EXPECT_EQ(host_port_length("h:1:can0"), 3u);
  EXPECT_EQ(host_port_length("[::1]:29536:can0:x"), 11u);
  EXPECT_EQ(host_port_length("h:1"), 3u);
  EXPECT_EQ(host_port_length("h"), 1u);
}

}  // namespace
}  // namespace rig
