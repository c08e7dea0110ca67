#include "rig/drivers/safety.h"

namespace rig::drivers {

std::string_view safety_trip_name(SafetyTrip t) {
  switch (t) {
    case SafetyTrip::none:
      return "none";
    case SafetyTrip::estop:
      return "estop";
    case SafetyTrip::interlock_open:
      return "interlock";
  }
  return "?";
}

SafetyTrip SafetyGuard::poll(bool rig_ready) {
  const SafetyTrip now = gpio_.estop_asserted()      ? SafetyTrip::estop
                         : !gpio_.interlock_closed() ? SafetyTrip::interlock_open
                                                     : SafetyTrip::none;
  if (now != SafetyTrip::none && (trip_ == SafetyTrip::none || ++since_stop_ >= restop_every)) {
    table_.stop_all(trip_ == SafetyTrip::none ? on_stop_done : Completion{});
    ++stops_;
    since_stop_ = 0;
  }
  trip_ = now;
  gpio_.set_ready(rig_ready && now == SafetyTrip::none);
  return now;
}

}  // namespace rig::drivers
