// Transport strings of rigd's configuration, parsed into typed specs.
// Accepted exactly (issue 6):
//   turntable:  modbus-tcp:HOST:PORT          modbus-rtu:DEVICE:BAUD:8N1
//               scpi-tcp:HOST:PORT            scpi-serial:DEVICE:BAUD  (8N1)
//   CAN:        socketcan:IFACE               socketcand:HOST:PORT:BUS
//               virtual:NAME  (in-process bus, tests)
//   GPIO:       none | emulated | gpiochipN:estop=17,interlock=18,ready=20
//               sim:HOST:PORT  (the emulator's lines, rig-gpio/1, proto/gpio-tcp.md)
// Malformed strings throw rig::InputError naming the string and the fix.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <variant>

namespace rig::drivers {

struct ModbusTcpSpec {
  std::string host;
  uint16_t port = 502;
};
struct ModbusRtuSpec {
  std::string device;  ///< serial device, e.g. /dev/ttyUSB0 or a pty
  int baud = 115200;   ///< bit/s
  int data_bits = 8;
  char parity = 'N';  ///< 'N', 'E' or 'O'
  int stop_bits = 1;
};
using TurntableSpec = std::variant<ModbusTcpSpec, ModbusRtuSpec>;

struct ScpiTcpSpec {
  std::string host;
  uint16_t port = 5025;
};
struct ScpiSerialSpec {
  std::string device;  ///< serial device or a pty
  int baud = 115200;   ///< a standard rate (termios), 8N1
};
using ScpiSpec = std::variant<ScpiTcpSpec, ScpiSerialSpec>;

struct SocketCanSpec {
  std::string iface;  ///< e.g. can0, vcan0
};
struct SocketcandSpec {
  std::string host;
  uint16_t port = 29536;
  std::string bus;  ///< bus name on the server, e.g. can0
};
struct VirtualCanSpec {
  std::string name;  ///< in-process bus name
};
using CanSpec = std::variant<SocketCanSpec, SocketcandSpec, VirtualCanSpec>;

/// A GPIO line: offset on the chip and its polarity ("!17" = active low).
struct GpioLineSpec {
  int offset = -1;  ///< -1 = not wired
  bool active_low = false;
  bool wired() const { return offset >= 0; }
};
struct GpioSpec {
  enum class Kind { none, emulated, chip, sim };
  Kind kind = Kind::none;
  std::string chip;  ///< gpiochip0 or /dev/gpiochip0
  std::string host;  ///< sim: the emulator's rig-gpio/1 server
  uint16_t port = 0;
  GpioLineSpec estop, interlock, ready;
};

TurntableSpec parse_turntable_spec(std::string_view s);
ScpiSpec parse_scpi_spec(std::string_view s);
/// Parses a CAN transport. With `rest` non-null, text after the transport's
/// own fields (":...") is returned there instead of being an error (the
/// canopen driver puts its node list behind the transport).
CanSpec parse_can_spec(std::string_view s, std::string* rest = nullptr);
GpioSpec parse_gpio_spec(std::string_view s);

std::string to_string(const TurntableSpec& s);
std::string to_string(const ScpiSpec& s);
std::string to_string(const CanSpec& s);
std::string to_string(const GpioSpec& s);

}  // namespace rig::drivers
