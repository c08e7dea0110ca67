// The emulated turntables of `rigsim serve --turntable`, by transport
// prefix: the emulator side of drivers/turntable_registry.h (a test checks
// that both list the same prefixes). Adding a protocol adds one line to the
// table in turntable_registry.cpp.
#pragma once

#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "rig/drivers/can_transport.h"
#include "rig/proto/word_codec.h"
#include "rig/sim/serve/emulated_rig.h"

namespace rig::sim::serve {

/// One emulated turntable on its wire, whatever the protocol.
class EmulatedTurntable {
 public:
  virtual ~EmulatedTurntable() = default;
  /// Binds / opens its transport (throws DriverError), then serves on a thread.
  virtual void start() = 0;
  virtual void stop() = 0;
  /// Fires injected faults due at simulated time t_s; call often.
  virtual void poll(double t_s) { (void)t_s; }
  /// One line for the end-of-serve report ("N Modbus requests", ...).
  virtual std::string summary() const = 0;
};

/// What every emulated turntable is built from.
struct EmulatedTurntableContext {
  SimTable& table;  ///< shared through table_mutex
  std::mutex& table_mutex;
  std::function<double()> sim_now_s;
  std::string_view imu_spec;  ///< the IMU's serving end (a CAN turntable may share its bus)
  drivers::CanTransport& imu_bus;
  proto::WordOrder word_order = proto::WordOrder::high_first;  ///< Modbus
  std::vector<std::string> faults;  ///< --turntable-fault strings (protocols that inject faults)
};

/// The registered prefixes, in the drivers' order.
std::vector<std::string> emulated_turntable_prefixes();
/// Builds (does not start) the emulated turntable `spec` names. Throws
/// InputError naming the string or a fault option.
std::unique_ptr<EmulatedTurntable> open_emulated_turntable(std::string_view spec,
                                                           EmulatedTurntableContext ctx);

}  // namespace rig::sim::serve
