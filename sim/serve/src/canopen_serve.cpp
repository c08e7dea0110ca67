#include "rig/sim/serve/canopen_serve.h"

#include <charconv>
#include <cstdio>

#include "fault_time.h"
#include "rig/base/input_error.h"
#include "rig/drivers/canopen_turntable.h"
#include "rig/sim/serve/can_server.h"

namespace rig::sim::serve {

namespace {
constexpr std::string_view kFaultForm =
    "silence:AXIS@T or emcy:AXIS:CODE@T with AXIS outer|middle|inner, CODE hex (0x4310), T "
    "simulated seconds (e.g. silence:inner@120, emcy:middle:0x4310@90)";
[[noreturn]] void fail(std::string_view s, const std::string& why) {
  throw InputError("--turntable-fault \"" + std::string(s) + "\": " + why + "; expected " +
                   std::string(kFaultForm));
}
}  // namespace

CanopenFault parse_canopen_fault(std::string_view s) {
  CanopenFault f;
  std::string_view body;
  if (const std::string why = split_fault_time(s, body, f.at_s); !why.empty()) fail(s, why);
  const size_t c1 = body.find(':');
  if (c1 == std::string_view::npos) fail(s, "no axis");
  const std::string_view kind = body.substr(0, c1);
  std::string_view rest = body.substr(c1 + 1);
  const size_t c2 = rest.find(':');
  const std::string_view axis = rest.substr(0, c2);
  f.axis = axis == "outer" ? 0 : axis == "middle" ? 1 : axis == "inner" ? 2 : -1;
  if (f.axis < 0) fail(s, "unknown axis \"" + std::string(axis) + "\"");
  if (kind == "silence") {
    if (c2 != std::string_view::npos) fail(s, "silence takes no code");
    f.kind = CanopenFault::Kind::silence;
  } else if (kind == "emcy") {
    if (c2 == std::string_view::npos) fail(s, "emcy needs a code");
    std::string_view code = rest.substr(c2 + 1);
    if (code.starts_with("0x") || code.starts_with("0X")) code.remove_prefix(2);
    unsigned v = 0;
    auto [p, ec] = std::from_chars(code.data(), code.data() + code.size(), v, 16);
    if (code.empty() || ec != std::errc() || p != code.data() + code.size() || v == 0 || v > 0xFFFF)
      fail(s, "code \"" + std::string(code) + "\" is not a hex error code 0x0001..0xFFFF");
    f.kind = CanopenFault::Kind::emcy;
    f.emcy_code = static_cast<uint16_t>(v);
  } else {
    fail(s, "unknown kind \"" + std::string(kind) + "\"");
  }
  return f;
}

CanopenServe::CanopenServe(std::string_view turntable_spec, std::string_view imu_spec,
                           drivers::CanTransport& imu_bus, SimTable& table, std::mutex& table_mutex,
                           std::function<double()> sim_now_s, std::vector<CanopenFault> faults)
    : faults_(std::move(faults)) {
  const auto spec = drivers::parse_canopen_spec(turntable_spec);
  const std::string bus = drivers::to_string(spec.can);
  drivers::CanTransport* t = &imu_bus;
  if (bus != drivers::to_string(drivers::parse_can_spec(imu_spec))) {
    own_bus_ = open_can_server(bus);
    t = own_bus_.get();
  }
  what_ = drivers::to_string(spec) + (own_bus_ ? "" : " (shared with the IMU)");
  Cia402Options o;
  o.node = spec.node;
  if (spec.counts_per_rev) o.counts_per_rev = spec.counts_per_rev;
  drives_ = std::make_unique<Cia402Drives>(*t, table, table_mutex, std::move(sim_now_s), o);
}

CanopenServe::~CanopenServe() {
  stop();
}

void CanopenServe::start() {
  drives_->start();
}
void CanopenServe::stop() {
  drives_->stop();
}

void CanopenServe::poll(double t_s) {
  static constexpr const char* kAxis[] = {"outer", "middle", "inner"};
  for (auto& f : faults_) {
    if (f.fired || t_s < f.at_s) continue;
    f.fired = true;
    if (f.kind == CanopenFault::Kind::silence) {
      drives_->silence(f.axis);
      std::fprintf(stderr, "rigsim serve: %s drive silenced at %.1f s (--canopen-fault)\n",
                   kAxis[f.axis], t_s);
    } else {
      drives_->raise_fault(f.axis, f.emcy_code);
      std::fprintf(stderr, "rigsim serve: %s drive fault EMCY 0x%04X at %.1f s (--canopen-fault)\n",
                   kAxis[f.axis], f.emcy_code, t_s);
    }
  }
}

std::string CanopenServe::summary() const {
  char b[160];
  std::snprintf(b, sizeof b, "CANopen drives: %llu frames in, %llu out, %llu SYNCs",
                static_cast<unsigned long long>(drives_->frames_received()),
                static_cast<unsigned long long>(drives_->frames_sent()),
                static_cast<unsigned long long>(drives_->syncs_seen()));
  return b;
}

}  // namespace rig::sim::serve
