#include "rig/proto/modbus_map.h"

namespace rig::proto::mb {

std::string fault_code_name(uint16_t code) {
  switch (code) {
    case kFaultNone:
      return "none";
    case kFaultEstop:
      return "estop";
    case kFaultInterlock:
      return "interlock open";
    case kFaultWatchdog:
      return "communication watchdog lapsed";
    case kFaultDrive:
      return "drive fault";
    case kFaultFollowingError:
      return "following error";
    default:
      return "vendor fault " + std::to_string(code);
  }
}

std::string axis_status_text(uint16_t bits) {
  static constexpr struct {
    uint16_t bit;
    const char* name;
  } kNames[] = {{kStInPosition, "in_position"},
                {kStMoving, "moving"},
                {kStAtRate, "at_rate"},
                {kStHomed, "homed"},
                {kStLimit, "limit"},
                {kStFault, "fault"}};
  std::string s;
  for (const auto& n : kNames) {
    if (bits & n.bit) {
      if (!s.empty()) s += ',';
      s += n.name;
    }
  }
  return s.empty() ? "-" : s;
}

}  // namespace rig::proto::mb
