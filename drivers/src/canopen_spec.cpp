// The canopen turntable's transport string (canopen_turntable.h).
#include <charconv>

#include "rig/base/input_error.h"
#include "rig/drivers/canopen_turntable.h"

namespace rig::drivers {

namespace {
constexpr std::string_view kForm =
    "canopen:<CAN transport>:outer=NODE,middle=NODE,inner=NODE[,cpr=COUNTS][,hb_timeout_ms=MS] "
    "with NODE in "
    "1..127 (e.g. canopen:socketcan:can0:outer=1,middle=2,inner=3 or "
    "canopen:socketcand:127.0.0.1:29536:can0:outer=1,middle=2,inner=3)";

[[noreturn]] void fail(std::string_view s, const std::string& why) {
  throw InputError("turntable transport \"" + std::string(s) + "\": " + why + "; expected " +
                   std::string(kForm));
}
}  // namespace

bool is_canopen_spec(std::string_view s) {
  return s.starts_with("canopen:");
}

CanopenSpec parse_canopen_spec(std::string_view s) {
  if (!is_canopen_spec(s)) fail(s, "not a canopen transport");
  CanopenSpec out;
  std::string nodes;
  try {
    out.can = parse_can_spec(s.substr(8), &nodes);
  } catch (const InputError& e) {
    fail(s, std::string("its bus: ") + e.what());
  }
  if (nodes.empty()) fail(s, "no node ids after the bus");
  std::array<bool, kNumAxes> given{};
  bool cpr_given = false, hb_given = false;
  size_t pos = 0;
  while (pos <= nodes.size()) {
    const size_t comma = std::min(nodes.find(',', pos), nodes.size());
    const std::string item = nodes.substr(pos, comma - pos);
    pos = comma + 1;
    const size_t eq = item.find('=');
    if (eq == std::string::npos) fail(s, "\"" + item + "\" is not NAME=VALUE");
    const std::string name = item.substr(0, eq), val = item.substr(eq + 1);
    unsigned long v = 0;
    auto [p, ec] = std::from_chars(val.data(), val.data() + val.size(), v);
    const bool num = !val.empty() && ec == std::errc() && p == val.data() + val.size();
    if (name == "cpr") {
      if (cpr_given) fail(s, "cpr given twice");
      if (!num || v < 360 || v > (1ul << 30))
        fail(s, "cpr \"" + val + "\" is not a number of counts per revolution in 360..2^30");
      out.counts_per_rev = static_cast<uint32_t>(v);
      cpr_given = true;
      continue;
    }
    if (name == "hb_timeout_ms") {
      if (hb_given) fail(s, "hb_timeout_ms given twice");
      if (!num || v < 50 || v > 60000)
        fail(s, "hb_timeout_ms \"" + val + "\" is not a heartbeat timeout in 50..60000 ms");
      out.heartbeat_timeout_ms = static_cast<uint32_t>(v);
      hb_given = true;
      continue;
    }
    int axis = -1;
    for (Axis a : kAxes)
      if (name == axis_name(a)) axis = static_cast<int>(a);
    if (axis < 0)
      fail(s, "unknown field \"" + name + "\" (outer, middle, inner, cpr, hb_timeout_ms)");
    if (given[axis]) fail(s, name + " given twice");
    if (!num || v < 1 || v > 127)
      fail(s, "node id \"" + val + "\" of the " + name + " axis is not a number in 1..127");
    out.node[axis] = static_cast<uint8_t>(v);
    given[axis] = true;
  }
  for (Axis a : kAxes)
    if (!given[static_cast<int>(a)])
      fail(s, "the " + std::string(axis_name(a)) + " axis has no node id");
  for (int i = 0; i < kNumAxes; ++i)
    for (int j = i + 1; j < kNumAxes; ++j)
      if (out.node[i] == out.node[j])
        fail(s, "the " + std::string(axis_name(kAxes[i])) + " and " +
                    std::string(axis_name(kAxes[j])) + " axes share node id " +
                    std::to_string(out.node[i]) + " (each drive needs its own)");
  return out;
}

std::string to_string(const CanopenSpec& s) {
  std::string r = "canopen:" + to_string(s.can) + ":";
  for (Axis a : kAxes)
    r += std::string(axis_name(a)) + "=" + std::to_string(s.node[static_cast<int>(a)]) +
         (a == Axis::inner ? "" : ",");
  if (s.counts_per_rev) r += ",cpr=" + std::to_string(s.counts_per_rev);
  if (s.heartbeat_timeout_ms) r += ",hb_timeout_ms=" + std::to_string(s.heartbeat_timeout_ms);
  return r;
}

}  // namespace rig::drivers
