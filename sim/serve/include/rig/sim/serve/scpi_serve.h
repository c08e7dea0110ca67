// The SCPI turntable of `rigsim serve --turntable scpi-tcp:HOST:PORT` (or
// scpi-serial:DEVICE:BAUD, e.g. one end of a socat pty pair): the command
// tree of proto/scpi-turntable.md over the shared SimTable, with the
// scheduled faults of --turntable-fault and test hooks. One thread serves
// every connection; each connection has its own input and error queue; the
// communication watchdog runs on wall time.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "rig/sim/serve/emulated_rig.h"

namespace rig::sim::serve {

/// A fault to inject at simulated time at_s (--turntable-fault):
///   estop@T             the table's e-stop asserts (latched until restart)
///   interlock-open@T    the door interlock opens (latched until restart)
///   silence:AXIS@T      the axis' drive goes silent: lines commanding it go unanswered
///   mute@T              the controller hangs: nothing is answered any more
///   garbage@T           the next reply to a command line (no :READ:AXIS?) is garbled
///   error:CODE@T        an entry CODE,"Injected fault" in every error queue
///   idn:MODEL@T         *IDN? answers MODEL without the protocol token
struct ScpiFault {
  enum class Kind { estop, interlock_open, silence, mute, garbage, error, idn };
  Kind kind = Kind::estop;
  int axis = 0;      ///< silence
  int code = 0;      ///< error
  std::string text;  ///< idn: the model
  double at_s = 0;   ///< simulated time (s)
  bool fired = false;
};
/// Throws InputError naming the option and the forms.
ScpiFault parse_scpi_fault(std::string_view s);

class ScpiServe {
 public:
  ScpiServe(std::string_view turntable_spec, SimTable& table, std::mutex& table_mutex,
            std::function<double()> sim_now_s, std::vector<ScpiFault> faults = {});
  ~ScpiServe();
  /// Binds / opens the device (throws DriverError), then serves on a thread.
  void start();
  void stop();
  /// Fires the faults due at simulated time t_s; call often.
  void poll(double t_s);
  /// "SCPI table: N lines, M replies, K error-queue entries".
  std::string summary() const;
  /// The bound TCP port (0 for serial).
  uint16_t port() const;

  // Test hooks (any thread); the faults above use them.
  void apply(const ScpiFault& f);
  /// The next `n` lines with a :MODE: unit go unanswered and are not executed.
  void drop_next_mode_lines(int n);
  /// The table stops serving for `ms` (as under SIGSTOP; its watchdog does
  /// not hear the master), then answers what queued up meanwhile.
  void stall_for(int ms);
  /// :STOP:ALL units received so far, and the host time of the last one.
  struct Stops {
    uint64_t count = 0;
    std::chrono::steady_clock::time_point last{};
  };
  Stops stops() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::vector<ScpiFault> faults_;
};

}  // namespace rig::sim::serve
