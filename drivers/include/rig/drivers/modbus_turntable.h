// Turntable over Modbus TCP or RTU (libmodbus), register map
// proto/modbus-turntable.md: a TurntableProtocol behind the TurntableWorker.
// Requests run on the worker's thread; over TCP a stop goes on a second
// connection (the stop link) at once, over RTU between two requests.
#pragma once

#include <chrono>
#include <memory>

#include "rig/drivers/transport_spec.h"
#include "rig/drivers/turntable_worker.h"
#include "rig/proto/word_codec.h"

namespace rig::drivers {

/// The worker's options (poll period = state poll and watchdog refresh,
/// connect attempts, back-off) and Modbus's own.
struct ModbusOptions : WorkerOptions {
  proto::WordOrder word_order = proto::WordOrder::high_first;
  int slave_id = 1;
  std::chrono::milliseconds response_timeout{250};   ///< per request
  std::chrono::milliseconds watchdog_timeout{1000};  ///< written to the table; 0 = off
  int request_retries = 1;  ///< extra tries of a timed-out request (after a flush)
};

class ModbusTurntable final : public TurntableWorker {
 public:
  ModbusTurntable(TurntableSpec spec, ModbusOptions opt = {});
};

}  // namespace rig::drivers
