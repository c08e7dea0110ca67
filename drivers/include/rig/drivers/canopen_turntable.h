// Turntable of three CiA 402 servo drives on CANopen (proto/canopen-turntable.md):
// a small CANopen master (NMT, SYNC producer, heartbeat producer and
// consumer, expedited SDO client, fixed PDO mapping set by SDO at start-up,
// EMCY decoding) over any CanTransport (socketcan:, socketcand:, virtual:).
//
//   canopen:socketcan:can0:outer=1,middle=2,inner=3
//   canopen:socketcand:127.0.0.1:29536:can0:outer=1,middle=2,inner=3[,cpr=16777216]
//          [,hb_timeout_ms=500]
//
// A TurntableProtocol behind the TurntableWorker: bus traffic runs on the
// worker's thread (connect() runs the start-up on the caller's thread
// before starting it); the stop lane sends its quick stops from its own.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "rig/drivers/transport_spec.h"
#include "rig/drivers/turntable_worker.h"

namespace rig::drivers {

struct CanopenSpec {
  CanSpec can;                           ///< the bus
  std::array<uint8_t, kNumAxes> node{};  ///< node id of the outer, middle, inner drive (1..127)
  uint32_t counts_per_rev = 0;           ///< position counts per axis revolution; 0 = read 0x608F
  uint32_t heartbeat_timeout_ms = 0;     ///< "hb_timeout_ms=" (ms); 0 = CanopenOptions' value
};

/// True if `s` names a canopen turntable ("canopen:...").
bool is_canopen_spec(std::string_view s);
/// Parses "canopen:<CAN transport>:outer=N,middle=N,inner=N[,cpr=N][,hb_timeout_ms=N]".
/// Throws InputError naming the field and the fix.
CanopenSpec parse_canopen_spec(std::string_view s);
std::string to_string(const CanopenSpec& s);

/// The worker's options (connect attempts, back-off; its poll period is
/// sync_period) and CANopen's own.
struct CanopenOptions : WorkerOptions {
  /// SYNC producer period = state update period; set_poll_period() changes it (>= 2 ms).
  std::chrono::milliseconds sync_period{10};
  std::chrono::milliseconds heartbeat_period{50};  ///< master's and drives' heartbeat producer
  /// A drive silent this long is lost; also written to each drive (0x1016)
  /// as its consumer time for the master's heartbeat.
  std::chrono::milliseconds heartbeat_timeout{1000};
  std::chrono::milliseconds sdo_timeout{300};     ///< per expedited SDO transfer
  std::chrono::milliseconds state_timeout{2000};  ///< a CiA 402 transition or set-point ack
  uint8_t master_node = 0x7F;  ///< node id of the master's heartbeat (0x700 + id)
  /// Events worth a log line (EMCY, heartbeat loss, boot-ups, NMT), on the
  /// driver's thread; default: stderr with a "canopen:" prefix.
  std::function<void(const std::string&)> log;
};

class CanopenTurntable final : public TurntableWorker {
 public:
  CanopenTurntable(CanopenSpec spec, CanopenOptions opt = {});

  /// Bus counters for tests and status: SYNCs sent, TPDOs received, EMCYs.
  struct Counters {
    uint64_t syncs = 0, tpdos = 0, emcys = 0, heartbeats = 0, sdo_transfers = 0;
  };
  Counters counters() const;

 private:
  struct Protocol;
  CanopenTurntable(std::unique_ptr<Protocol> p, const CanopenOptions& opt);
  static WorkerOptions worker_options(const CanopenOptions& opt);
  const Protocol* protocol_ = nullptr;
};

/// Opens a canopen turntable with `opt` (not connected).
std::unique_ptr<Turntable> open_canopen_turntable(std::string_view spec, CanopenOptions opt = {});

}  // namespace rig::drivers
