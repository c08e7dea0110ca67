// Modbus TCP / RTU slave answering the turntable register map
// (proto/modbus-turntable.md) over a TableBackend. One thread serves every
// client; the communication watchdog runs on wall time and, when it lapses,
// stops every axis.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "rig/drivers/transport_spec.h"
#include "rig/proto/word_codec.h"
#include "rig/sim/serve/table_backend.h"

namespace rig::sim::serve {

struct SlaveOptions {
  proto::WordOrder word_order = proto::WordOrder::high_first;
  int slave_id = 1;
};

class ModbusSlave {
 public:
  /// `table` is shared with others through `table_mutex`; `sim_now_s`
  /// gives the simulated time to advance the table to before each answer.
  ModbusSlave(TableBackend& table, std::mutex& table_mutex, std::function<double()> sim_now_s,
              drivers::TurntableSpec spec, SlaveOptions opt = {});
  ~ModbusSlave();
  /// Binds / opens the device; throws DriverError. Then serves on a thread.
  void start();
  void stop();
  /// Wall-clock watchdog check; also run by the serving thread every 10 ms.
  uint64_t requests() const { return requests_.load(); }
  uint64_t exceptions() const { return exceptions_.load(); }
  /// For tests: make the next `n` requests go unanswered (a timeout).
  void drop_next(int n) { drop_.store(n); }
  /// For tests: the slave stops serving for `ms` (as under SIGSTOP), then
  /// answers every request that queued up meanwhile, late.
  void stall_for(int ms) { stall_ms_.store(ms); }
  /// For tests: requests that write the block of `axis` (0..2) go
  /// unanswered from now on, as from a drive that stopped answering.
  void mute_axis(int axis) { muted_axes_.fetch_or(1u << axis); }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::atomic<uint64_t> requests_{0}, exceptions_{0};
  std::atomic<int> drop_{0};
  std::atomic<int> stall_ms_{0};
  std::atomic<unsigned> muted_axes_{0};
};

}  // namespace rig::sim::serve
