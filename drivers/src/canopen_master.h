// The CANopen master subset behind CanopenTurntable: one object used by one
// thread at a time, except send() and send_rpdo*(), which the stop lane may
// call from its own thread (sends are serialised). It owns the periodic duties (SYNC producer,
// heartbeat producer, heartbeat consumer) and runs them from pump_until(), which every blocking
// exchange (SDO, waiting for a statusword) goes through, so a long SDO never starves SYNC or the
// heartbeats. Frames are decoded into per-node latest values (TPDO1/2, heartbeat, EMCY) without
// allocating.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>

#include "rig/drivers/can_transport.h"
#include "rig/drivers/error.h"
#include "rig/drivers/turntable.h"
#include "rig/proto/canopen.h"

namespace rig::drivers::canopen {

namespace co = proto::canopen;
using Clock = std::chrono::steady_clock;

/// What the master knows of one drive, from its frames.
struct NodeImage {
  uint8_t id = 0;
  uint16_t statusword = 0;
  int32_t position_counts = 0;    ///< 0x6064 as sent (counts, wraps at 2^32)
  int8_t mode_display = 0;        ///< 0x6061
  int32_t velocity_counts_s = 0;  ///< 0x606C (counts/s)
  uint16_t error_code = 0;        ///< 0x603F
  bool tpdo1_this_cycle = false, tpdo2_this_cycle = false;
  uint64_t tpdo1_count = 0;
  Clock::time_point last_heartbeat{};
  bool heartbeat_seen = false;
  bool lost = false;  ///< heartbeat consumer timed out (latched until clear_lost)
  co::NmtState nmt = co::NmtState::boot_up;
  uint64_t boot_ups = 0;
};

struct MasterTiming {
  std::chrono::milliseconds sync_period{10};
  std::chrono::milliseconds heartbeat_period{50};
  std::chrono::milliseconds heartbeat_timeout{1000};
  std::chrono::milliseconds sdo_timeout{300};
  uint8_t master_node = 0x7F;
};

/// Events, called from pump_until() on the calling thread.
struct MasterEvents {
  std::function<void(int node_index, const co::Emcy&)> emcy;
  std::function<void(int node_index)> heartbeat_lost;
  std::function<void(int node_index)> boot_up;
  /// Right before each SYNC: the previous cycle's images are complete or not.
  std::function<void(bool complete)> cycle;
};

/// An SDO transfer failed: no answer, or the drive aborted it.
struct SdoError : DriverError {
  SdoError(const std::string& what, bool timeout, uint32_t code)
      : DriverError(what), timed_out(timeout), abort_code(code) {}
  bool timed_out;
  uint32_t abort_code;
};

class Master {
 public:
  Master(CanTransport& bus, std::array<uint8_t, kNumAxes> nodes, MasterTiming t, std::string what,
         MasterEvents ev);

  /// Starts or stops SYNC and the master's heartbeat (off during start-up's
  /// NMT resets; on before the drives' consumers are configured).
  void set_periodic(bool sync_on, bool heartbeat_on);
  void nmt(co::NmtCommand c, uint8_t node);
  /// Expedited SDO upload; throws SdoError naming node, axis and object.
  uint32_t sdo_upload(int node_index, uint16_t index, uint8_t sub);
  void sdo_download(int node_index, uint16_t index, uint8_t sub, uint32_t value, uint8_t size);
  /// RPDO1 (controlword + target position) or RPDO2 (controlword + target velocity).
  void send_rpdo1(int node_index, uint16_t controlword, int32_t target_counts);
  void send_rpdo2(int node_index, uint16_t controlword, int32_t target_counts_s);
  /// Any frame; thread-safe. Throws LinkError.
  void send(const CanFrame& f);
  /// Checked at every pump step: true ends the wait with StopRaised.
  void set_interrupt(std::function<bool()> f) { interrupted_ = std::move(f); }
  /// SYNC period from the next SYNC on.
  void set_sync_period(std::chrono::milliseconds p);
  std::chrono::milliseconds sync_period() const { return t_.sync_period; }

  /// Services the bus until `done()` holds (true) or `deadline` (false).
  /// Throws StopRaised when the interrupt (set_interrupt) says so, LinkError
  /// when the bus fails.
  template <class Pred>
  bool pump_until(Clock::time_point deadline, Pred&& done) {
    for (;;) {
      check_interrupt();
      if (done()) return true;
      const auto now = Clock::now();
      if (now >= deadline) return false;
      step(deadline);
    }
  }
  /// Services the bus for `d`.
  void pump_for(std::chrono::milliseconds d) {
    pump_until(Clock::now() + d, [] { return false; });
  }

  NodeImage& node(int i) { return nodes_[i]; }
  const NodeImage& node(int i) const { return nodes_[i]; }
  void clear_lost(int i);
  /// Heartbeat monitoring of node i (off until its consumer is armed).
  void monitor(int i, bool on);

  uint64_t syncs() const { return syncs_; }
  uint64_t tpdos() const { return tpdos_; }
  uint64_t emcys() const { return emcys_; }
  uint64_t heartbeats() const { return heartbeats_; }
  uint64_t sdo_transfers() const { return sdo_transfers_; }
  /// "node 2 (middle axis)".
  std::string node_name(int i) const;

 private:
  void step(Clock::time_point deadline);
  void check_interrupt() const;
  void handle(const CanFrame& f, Clock::time_point now);
  void service_timers(Clock::time_point now);
  int index_of(uint32_t node_id) const;
  co::SdoResponse transfer(int node_index, const CanFrame& req, const char* verb);

  CanTransport& bus_;
  std::array<NodeImage, kNumAxes> nodes_{};
  std::array<bool, kNumAxes> monitored_{};
  MasterTiming t_;
  std::string what_;
  MasterEvents ev_;
  std::function<bool()> interrupted_;
  std::mutex tx_m_;
  bool sync_on_ = false, hb_on_ = false;
  Clock::time_point next_sync_{}, next_hb_{};
  // The one SDO transfer in flight (client side).
  int sdo_node_ = -1;
  bool sdo_answered_ = false;
  co::SdoResponse sdo_resp_{};
  std::array<CanFrame, 64> rx_{};
  uint64_t syncs_ = 0, tpdos_ = 0, emcys_ = 0, heartbeats_ = 0, sdo_transfers_ = 0;
};

/// "0x6081:00 (profile velocity)".
std::string object_name(uint16_t index, uint8_t sub);

}  // namespace rig::drivers::canopen
