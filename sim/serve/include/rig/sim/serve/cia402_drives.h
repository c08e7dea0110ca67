// Three emulated CiA 402 servo drives (one per axis of SimTable) on a CAN
// transport: NMT slave, heartbeat producer and consumer (the master's),
// expedited SDO server over a small object dictionary, PDO mapping set by
// SDO, TPDOs on SYNC, EMCY on faults, the CiA 402 power state machine and
// the profile position / velocity modes driving the emulator's axis physics.
// The wire contract is proto/canopen-turntable.md. One thread serves the bus.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>

#include "rig/drivers/can_transport.h"
#include "rig/sim/serve/emulated_rig.h"

namespace rig::sim::serve {

struct Cia402Options {
  std::array<uint8_t, 3> node{1, 2, 3};  ///< node id of the outer, middle, inner drive
  uint32_t counts_per_rev = 1u << 24;    ///< 0x608F: position counts per revolution
  uint32_t vendor_id = 0x00524947;       ///< 0x1018:01 ("RIG")
  uint32_t product_code = 402;           ///< 0x1018:02
};

class Cia402Drives {
 public:
  /// `table` is shared through `table_mutex`; `sim_now_s` is the simulated
  /// time to advance it to before acting on frames.
  Cia402Drives(drivers::CanTransport& bus, SimTable& table, std::mutex& table_mutex,
               std::function<double()> sim_now_s, Cia402Options opt = {});
  ~Cia402Drives();
  void start();
  void stop();

  // Failure hooks (tests, `rigsim serve --canopen-fault`), thread-safe.
  /// The drive of `axis` loses power: it stops sending anything and its axis brakes.
  void silence(int axis);
  /// A drive fault with EMCY `code` (e.g. 0x4310): the axis brakes, the drive enters fault.
  void raise_fault(int axis, uint16_t emcy_code);
  /// The drive of `axis` never answers SDOs for object `index` (0 = answers all).
  void ignore_sdo(int axis, uint16_t index);

  uint64_t frames_received() const { return rx_.load(); }
  uint64_t frames_sent() const { return tx_.load(); }
  uint64_t syncs_seen() const { return syncs_.load(); }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::atomic<uint64_t> rx_{0}, tx_{0}, syncs_{0};
};

}  // namespace rig::sim::serve
