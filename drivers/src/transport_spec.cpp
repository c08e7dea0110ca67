#include "rig/drivers/transport_spec.h"

#include <algorithm>
#include <charconv>
#include <vector>

#include "rig/base/host_port.h"
#include "rig/base/input_error.h"

namespace rig::drivers {
namespace {

std::vector<std::string_view> split(std::string_view s, char sep) {
  std::vector<std::string_view> out;
  size_t start = 0;
  for (size_t i = 0; i <= s.size(); ++i) {
    if (i == s.size() || s[i] == sep) {
      out.push_back(s.substr(start, i - start));
      start = i + 1;
    }
  }
  return out;
}

[[noreturn]] void fail(std::string_view what, std::string_view s, std::string_view why,
                       std::string_view form) {
  throw InputError(std::string(what) + " \"" + std::string(s) + "\": " + std::string(why) +
                   "; expected " + std::string(form));
}

bool parse_int(std::string_view t, long& v) {
  if (t.empty()) return false;
  auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
  return ec == std::errc() && p == t.data() + t.size();
}

/// The HOST:PORT of a transport string, in that string's message form.
HostPort host_port(std::string_view what, std::string_view s, std::string_view hp,
                   std::string_view form) {
  std::string why;
  const auto r = try_parse_host_port(hp, why);
  if (!r) fail(what, s, why, form);
  return *r;
}

constexpr std::string_view kTcpForm = "modbus-tcp:HOST:PORT (e.g. modbus-tcp:127.0.0.1:1502)";
constexpr std::string_view kRtuForm =
    "modbus-rtu:DEVICE:BAUD:8N1 (e.g. modbus-rtu:/dev/ttyUSB0:115200:8N1)";
constexpr std::string_view kCanopenForm =
    "canopen:CAN-TRANSPORT:outer=NODE,middle=NODE,inner=NODE (e.g. "
    "canopen:socketcand:127.0.0.1:29536:can0:outer=1,middle=2,inner=3)";
constexpr std::string_view kScpiTcpForm = "scpi-tcp:HOST:PORT (e.g. scpi-tcp:127.0.0.1:5025)";
constexpr std::string_view kScpiSerialForm =
    "scpi-serial:DEVICE:BAUD (8N1; e.g. scpi-serial:/dev/ttyUSB0:115200)";
constexpr long kSerialBauds[] = {1200,    2400,    4800,    9600,    19200,   38400,   57600,
                                 115200,  230400,  460800,  500000,  576000,  921600,  1000000,
                                 1152000, 1500000, 2000000, 2500000, 3000000, 3500000, 4000000};
constexpr std::string_view kCanForm =
    "socketcan:IFACE, socketcand:HOST:PORT:BUS or virtual:NAME (e.g. "
    "socketcand:127.0.0.1:29536:can0)";
constexpr std::string_view kGpioForm =
    "none, emulated, sim:HOST:PORT (the emulator's lines, e.g. sim:127.0.0.1:1503), or "
    "gpiochipN:estop=LINE,interlock=LINE,ready=LINE (e.g. "
    "gpiochip0:estop=17,interlock=18,ready=20; \"!17\" for active low)";

}  // namespace

TurntableSpec parse_turntable_spec(std::string_view s) {
  constexpr std::string_view what = "turntable transport";
  if (s == "modbus-tcp" || s.starts_with("modbus-tcp:")) {
    const HostPort hp = host_port(what, s, s.substr(std::min<size_t>(11, s.size())), kTcpForm);
    return ModbusTcpSpec{hp.host, hp.port};
  }
  const auto f = split(s, ':');
  if (f[0] == "modbus-rtu") {
    if (f.size() != 4) fail(what, s, "wrong number of fields", kRtuForm);
    ModbusRtuSpec r;
    if (f[1].empty()) fail(what, s, "the device is empty", kRtuForm);
    r.device = std::string(f[1]);
    long baud = 0;
    if (!parse_int(f[2], baud) || baud < 300 || baud > 4000000)
      fail(what, s, "baud rate \"" + std::string(f[2]) + "\" is not a number in 300..4000000",
           kRtuForm);
    r.baud = static_cast<int>(baud);
    const auto fr = f[3];
    if (fr.size() != 3 || fr[0] < '5' || fr[0] > '8' ||
        (fr[1] != 'N' && fr[1] != 'E' && fr[1] != 'O') || (fr[2] != '1' && fr[2] != '2'))
      fail(what, s, "character format \"" + std::string(fr) + "\" is not like 8N1, 8E1, 7O2",
           kRtuForm);
    r.data_bits = fr[0] - '0';
    r.parity = fr[1];
    r.stop_bits = fr[2] - '0';
    return r;
  }
  fail(what, s, "unknown kind \"" + std::string(f[0]) + "\"",
       std::string(kTcpForm) + ", " + std::string(kRtuForm) + ", " + std::string(kScpiTcpForm) +
           ", " + std::string(kScpiSerialForm) + " or " + std::string(kCanopenForm));
}

ScpiSpec parse_scpi_spec(std::string_view s) {
  constexpr std::string_view what = "turntable transport";
  if (s == "scpi-tcp" || s.starts_with("scpi-tcp:")) {
    const HostPort hp = host_port(what, s, s.substr(std::min<size_t>(9, s.size())), kScpiTcpForm);
    return ScpiTcpSpec{hp.host, hp.port};
  }
  const auto f = split(s, ':');
  if (f[0] == "scpi-serial") {
    if (f.size() != 3) fail(what, s, "wrong number of fields", kScpiSerialForm);
    if (f[1].empty()) fail(what, s, "the device is empty", kScpiSerialForm);
    long baud = 0;
    if (!parse_int(f[2], baud) ||
        std::find(std::begin(kSerialBauds), std::end(kSerialBauds), baud) == std::end(kSerialBauds))
      fail(what, s,
           "baud rate \"" + std::string(f[2]) +
               "\" is not a standard rate (1200, 2400, ... 115200, 230400, ... 4000000)",
           kScpiSerialForm);
    return ScpiSerialSpec{std::string(f[1]), static_cast<int>(baud)};
  }
  parse_turntable_spec(s);  // names every form
  fail(what, s, "not an SCPI transport", kScpiTcpForm);
}

CanSpec parse_can_spec(std::string_view s, std::string* rest) {
  constexpr std::string_view what = "CAN transport";
  auto f = split(s, ':');
  auto take = [&](size_t n) {
    if (f.size() < n) fail(what, s, "too few fields", kCanForm);
    if (f.size() > n) {
      if (!rest) fail(what, s, "too many fields", kCanForm);
      const size_t off = static_cast<size_t>(f[n].data() - s.data());
      *rest = std::string(s.substr(off));
    } else if (rest) {
      rest->clear();
    }
  };
  if (f[0] == "socketcan") {
    take(2);
    if (f[1].empty() || f[1].size() > 15)
      fail(what, s, "interface name must be 1..15 characters", kCanForm);
    return SocketCanSpec{std::string(f[1])};
  }
  if (f[0] == "socketcand") {
    // socketcand:HOST:PORT:BUS[:REST], HOST perhaps "[V6]".
    const std::string_view body = s.substr(std::min<size_t>(11, s.size()));
    const size_t n = host_port_length(body);
    if (n == body.size()) fail(what, s, "too few fields", kCanForm);
    const HostPort hp = host_port(what, s, body.substr(0, n), kCanForm);
    const std::string_view after = body.substr(n + 1);
    const size_t c = after.find(':');
    const std::string_view bus = after.substr(0, c);
    if (c != std::string_view::npos) {
      if (!rest) fail(what, s, "too many fields", kCanForm);
      *rest = std::string(after.substr(c + 1));
    } else if (rest) {
      rest->clear();
    }
    if (bus.empty() || bus.size() > 16)
      fail(what, s, "bus name must be 1..16 characters", kCanForm);
    return SocketcandSpec{hp.host, hp.port, std::string(bus)};
  }
  if (f[0] == "virtual") {
    take(2);
    if (f[1].empty()) fail(what, s, "the bus name is empty", kCanForm);
    return VirtualCanSpec{std::string(f[1])};
  }
  fail(what, s, "unknown kind \"" + std::string(f[0]) + "\"", kCanForm);
}

GpioSpec parse_gpio_spec(std::string_view s) {
  constexpr std::string_view what = "GPIO";
  GpioSpec g;
  if (s == "none") return g;
  if (s == "emulated") {
    g.kind = GpioSpec::Kind::emulated;
    return g;
  }
  if (s.starts_with("sim:")) {
    std::string why;
    const auto hp = try_parse_host_port(s.substr(4), why);
    if (!hp) fail(what, s, "sim needs HOST:PORT: " + why, kGpioForm);
    g.kind = GpioSpec::Kind::sim;
    g.host = hp->host;
    g.port = hp->port;
    return g;
  }
  const size_t colon = s.find(':');
  const std::string_view chip = s.substr(0, colon);
  const bool dev_path = chip.starts_with("/dev/gpiochip");
  if (!chip.starts_with("gpiochip") && !dev_path)
    fail(what, s, "unknown kind \"" + std::string(chip) + "\"", kGpioForm);
  g.kind = GpioSpec::Kind::chip;
  g.chip = std::string(chip);
  if (colon == std::string_view::npos) fail(what, s, "no lines given", kGpioForm);
  for (auto item : split(s.substr(colon + 1), ',')) {
    const size_t eq = item.find('=');
    if (eq == std::string_view::npos)
      fail(what, s, "\"" + std::string(item) + "\" is not NAME=LINE", kGpioForm);
    const auto name = item.substr(0, eq);
    auto val = item.substr(eq + 1);
    GpioLineSpec l;
    if (!val.empty() && val[0] == '!') {
      l.active_low = true;
      val.remove_prefix(1);
    }
    long off = 0;
    if (!parse_int(val, off) || off < 0 || off > 1023)
      fail(what, s,
           "line \"" + std::string(val) + "\" of " + std::string(name) +
               " is not a number in 0..1023",
           kGpioForm);
    l.offset = static_cast<int>(off);
    GpioLineSpec* dst = name == "estop"       ? &g.estop
                        : name == "interlock" ? &g.interlock
                        : name == "ready"     ? &g.ready
                                              : nullptr;
    if (!dst)
      fail(what, s, "unknown line name \"" + std::string(name) + "\" (estop, interlock, ready)",
           kGpioForm);
    if (dst->wired()) fail(what, s, std::string(name) + " given twice", kGpioForm);
    *dst = l;
  }
  return g;
}

std::string to_string(const TurntableSpec& s) {
  if (auto* t = std::get_if<ModbusTcpSpec>(&s))
    return "modbus-tcp:" + rig::to_string(HostPort{t->host, t->port});
  const auto& r = std::get<ModbusRtuSpec>(s);
  return "modbus-rtu:" + r.device + ":" + std::to_string(r.baud) + ":" +
         std::to_string(r.data_bits) + r.parity + std::to_string(r.stop_bits);
}

std::string to_string(const ScpiSpec& s) {
  if (auto* t = std::get_if<ScpiTcpSpec>(&s))
    return "scpi-tcp:" + rig::to_string(HostPort{t->host, t->port});
  const auto& r = std::get<ScpiSerialSpec>(s);
  return "scpi-serial:" + r.device + ":" + std::to_string(r.baud);
}

std::string to_string(const CanSpec& s) {
  if (auto* c = std::get_if<SocketCanSpec>(&s)) return "socketcan:" + c->iface;
  if (auto* c = std::get_if<SocketcandSpec>(&s))
    return "socketcand:" + rig::to_string(HostPort{c->host, c->port}) + ":" + c->bus;
  return "virtual:" + std::get<VirtualCanSpec>(s).name;
}

std::string to_string(const GpioSpec& g) {
  switch (g.kind) {
    case GpioSpec::Kind::none:
      return "none";
    case GpioSpec::Kind::emulated:
      return "emulated";
    case GpioSpec::Kind::sim:
      return "sim:" + rig::to_string(HostPort{g.host, g.port});
    case GpioSpec::Kind::chip:
      break;
  }
  std::string out = g.chip + ":";
  bool first = true;
  auto add = [&](const char* n, const GpioLineSpec& l) {
    if (!l.wired()) return;
    if (!first) out += ',';
    first = false;
    out += std::string(n) + "=" + (l.active_low ? "!" : "") + std::to_string(l.offset);
  };
  add("estop", g.estop);
  add("interlock", g.interlock);
  add("ready", g.ready);
  return out;
}

}  // namespace rig::drivers
