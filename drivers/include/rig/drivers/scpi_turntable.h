// Turntable driven by the SCPI command tree of proto/scpi-turntable.md
// (ACUTROL-style), over TCP (`scpi-tcp:HOST:PORT`) or a serial line
// (`scpi-serial:DEVICE:BAUD`, 8N1): a TurntableProtocol behind the
// TurntableWorker. Every line rigd sends ends with :SYSTEM:ERROR?, so each
// command's error-queue entry comes back with it. Over TCP a stop goes on a
// second connection (the stop link) at once; over a serial line (or a table
// that takes one connection) the stop lane writes `:STOP:ALL` between two
// lines on the one stream, under the write lock (it has no reply, so the
// replies the worker waits for stay in order).
#pragma once

#include <chrono>

#include "rig/drivers/transport_spec.h"
#include "rig/drivers/turntable_worker.h"

namespace rig::drivers {

/// The worker's options (poll period = state poll; the polls refresh the
/// table's watchdog) and SCPI's own.
struct ScpiOptions : WorkerOptions {
  /// A reply line must arrive within this (serial: plus the time to send the
  /// line and 256 characters at the baud rate), else LinkError.
  std::chrono::milliseconds reply_timeout{250};
  std::chrono::milliseconds connect_timeout{2000};   ///< TCP connect
  std::chrono::milliseconds watchdog_timeout{1000};  ///< :SYSTEM:WATCHDOG at open; 0 = off
};

class ScpiTurntable final : public TurntableWorker {
 public:
  ScpiTurntable(ScpiSpec spec, ScpiOptions opt = {});
};

}  // namespace rig::drivers
