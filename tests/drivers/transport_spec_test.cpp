#include <gtest/gtest.h>

#include "rig/base/input_error.h"
#include "rig/drivers/can_transport.h"
#include "rig/drivers/transport_spec.h"

using namespace rig::drivers;

TEST(TransportSpec, GoodStringsParseExactly) {
  auto t = std::get<ModbusTcpSpec>(parse_turntable_spec("modbus-tcp:127.0.0.1:1502"));
  EXPECT_EQ(t.host, "127.0.0.1");
  EXPECT_EQ(t.port, 1502);
  auto r = std::get<ModbusRtuSpec>(parse_turntable_spec("modbus-rtu:/dev/ttyUSB0:115200:8E1"));
  EXPECT_EQ(r.device, "/dev/ttyUSB0");
  EXPECT_EQ(r.baud, 115200);
  EXPECT_EQ(r.parity, 'E');
  EXPECT_EQ(std::get<SocketCanSpec>(parse_can_spec("socketcan:vcan0")).iface, "vcan0");
  auto s = std::get<SocketcandSpec>(parse_can_spec("socketcand:127.0.0.1:29536:can0"));
  EXPECT_EQ(s.port, 29536);
  EXPECT_EQ(s.bus, "can0");
  auto g = parse_gpio_spec("gpiochip0:estop=17,interlock=!18,ready=20");
  EXPECT_EQ(g.kind, GpioSpec::Kind::chip);
  EXPECT_EQ(g.estop.offset, 17);
  EXPECT_TRUE(g.interlock.active_low);
  EXPECT_EQ(g.ready.offset, 20);
  EXPECT_EQ(parse_gpio_spec("none").kind, GpioSpec::Kind::none);
  EXPECT_EQ(to_string(g), "gpiochip0:estop=17,interlock=!18,ready=20");
  EXPECT_EQ(to_string(parse_turntable_spec("modbus-rtu:/dev/pts/3:9600:8N1")),
            "modbus-rtu:/dev/pts/3:9600:8N1");
}

TEST(TransportSpec, CanopenStyleTailIsHandedBack) {
  std::string rest;
  auto s = parse_can_spec("socketcand:127.0.0.1:29536:can0:outer=1,middle=2,inner=3", &rest);
  EXPECT_EQ(std::get<SocketcandSpec>(s).bus, "can0");
  EXPECT_EQ(rest, "outer=1,middle=2,inner=3");
}

static std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const rig::InputError& e) {
    return e.what();
  }
  return "";
}

TEST(TransportSpec, MalformedStringsGiveClearErrors) {
  EXPECT_NE(error_of([] {
              parse_turntable_spec("modbus-tcp:127.0.0.1");
            }).find("expected modbus-tcp:HOST:PORT"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_turntable_spec("modbus-tcp:host:99999"); }).find("port \"99999\""),
            std::string::npos);
  EXPECT_NE(error_of([] {
              parse_turntable_spec("modbus-rtu:/dev/x:fast:8N1");
            }).find("baud rate \"fast\""),
            std::string::npos);
  EXPECT_NE(
      error_of([] { parse_turntable_spec("modbus-rtu:/dev/x:9600:8X1"); }).find("character format"),
      std::string::npos);
  EXPECT_NE(error_of([] { parse_turntable_spec("canbus:x"); }).find("unknown kind \"canbus\""),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_turntable_spec("canbus:x"); }).find("canopen:CAN-TRANSPORT"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_can_spec("socketcand:127.0.0.1:29536"); }).find("too few fields"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_can_spec("socketcan:can0:extra"); }).find("too many fields"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_can_spec(""); }).find("unknown kind"), std::string::npos);
  EXPECT_NE(error_of([] { parse_gpio_spec("gpiochip0:estop=x"); }).find("line \"x\" of estop"),
            std::string::npos);
  EXPECT_NE(
      error_of([] { parse_gpio_spec("gpiochip0:door=3"); }).find("unknown line name \"door\""),
      std::string::npos);
  EXPECT_NE(error_of([] { parse_gpio_spec("gpiochip0:estop=1,estop=2"); }).find("given twice"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_gpio_spec("spi0"); }).find("unknown kind"), std::string::npos);
}

// GIVEN transport strings with an IPv6 host (issue 13: the three HOST:PORT
// parsers had different rules; modbus-tcp and socketcand split on every ':')
// WHEN parsed by the one parser
// THEN "[V6]:PORT" works everywhere and prints back bracketed; an unbracketed
// IPv6 address and a port out of range are refused naming the string
TEST(TransportSpec, Ipv6HostsInBracketsEverywhere) {
  auto t = std::get<ModbusTcpSpec>(parse_turntable_spec("modbus-tcp:[::1]:1502"));
  EXPECT_EQ(t.host, "::1");
  EXPECT_EQ(t.port, 1502);
  EXPECT_EQ(to_string(TurntableSpec{t}), "modbus-tcp:[::1]:1502");
  std::string rest;
  auto s = std::get<SocketcandSpec>(parse_can_spec("socketcand:[::1]:29536:can0:outer=1", &rest));
  EXPECT_EQ(s.host, "::1");
  EXPECT_EQ(s.port, 29536);
  EXPECT_EQ(s.bus, "can0");
  EXPECT_EQ(rest, "outer=1");
  EXPECT_EQ(to_string(CanSpec{s}), "socketcand:[::1]:29536:can0");
  const auto g = parse_gpio_spec("sim:[::1]:1503");
  EXPECT_EQ(g.host, "::1");
  EXPECT_EQ(to_string(g), "sim:[::1]:1503");
  EXPECT_NE(error_of([] { parse_turntable_spec("modbus-tcp:::1:1502"); }).find("in brackets"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_gpio_spec("sim:::1:1503"); }).find("in brackets"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_can_spec("socketcand:h:0:can0"); }).find("port \"0\""),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_can_spec("socketcand"); }).find("too few fields"),
            std::string::npos);
}

// GIVEN a SocketCAN receive buffer the kernel capped (net.core.rmem_max)
// THEN the link's warning names the link, both sizes and the fix; a buffer
//      of the asked size gives none
TEST(CanRxBuffer, ACappedBufferIsNamedWithItsFix) {
  const std::string w = rig::drivers::can_rx_buffer_warning("socketcan:can0", 4u << 20, 212992u);
  EXPECT_NE(w.find("socketcan:can0: "), std::string::npos) << w;
  EXPECT_NE(w.find("208 KiB, not the 4096 KiB asked"), std::string::npos) << w;
  EXPECT_NE(w.find("sysctl -w net.core.rmem_max=4194304"), std::string::npos) << w;
  EXPECT_NE(w.find("~104 ms at 2 kHz"), std::string::npos) << w;
  EXPECT_EQ(rig::drivers::can_rx_buffer_warning("socketcan:can0", 4u << 20, 4u << 20), "");
  EXPECT_EQ(rig::drivers::can_rx_buffer_warning("socketcan:can0", 4u << 20, 8u << 20), "");
}
