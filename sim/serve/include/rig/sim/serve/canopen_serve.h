// The CANopen turntable of `rigsim serve --turntable canopen:...`: three
// emulated CiA 402 drives (cia402_drives.h) on the bus the transport string
// names, sharing the IMU's serving end when it is the same bus (one
// socketcand server carries both), and the scheduled faults of
// --canopen-fault for tests.
#pragma once

#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "rig/drivers/can_transport.h"
#include "rig/sim/serve/cia402_drives.h"
#include "rig/sim/serve/emulated_rig.h"

namespace rig::sim::serve {

/// A fault to inject at simulated time at_s: "silence:AXIS@T" (the drive
/// loses power: no heartbeat, nothing) or "emcy:AXIS:CODE@T" (a drive fault
/// with EMCY CODE, e.g. emcy:middle:0x4310@120).
struct CanopenFault {
  enum class Kind { silence, emcy };
  Kind kind = Kind::silence;
  int axis = 0;
  uint16_t emcy_code = 0;
  double at_s = 0;  ///< simulated time (s)
  bool fired = false;
};
/// Throws InputError naming the option and the form.
CanopenFault parse_canopen_fault(std::string_view s);

class CanopenServe {
 public:
  /// `imu_spec`/`imu_bus`: the IMU's serving end, reused when the drives'
  /// bus is the same one.
  CanopenServe(std::string_view turntable_spec, std::string_view imu_spec,
               drivers::CanTransport& imu_bus, SimTable& table, std::mutex& table_mutex,
               std::function<double()> sim_now_s, std::vector<CanopenFault> faults);
  ~CanopenServe();
  void start();
  void stop();
  /// Fires the faults due at simulated time t_s; call often.
  void poll(double t_s);
  /// "CANopen drives: N frames in, M out, K SYNCs".
  std::string summary() const;
  std::string describe() const { return what_; }

 private:
  std::string what_;
  std::unique_ptr<drivers::CanTransport> own_bus_;
  std::unique_ptr<Cia402Drives> drives_;
  std::vector<CanopenFault> faults_;
};

}  // namespace rig::sim::serve
