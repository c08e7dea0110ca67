// What every emulator-backed conformance rig shares: the emulated table
// (SimTable) its emulator serves, the mutex that emulator takes, and the
// table-side hooks that act on the table itself (e-stop, interlock, truth).
#pragma once

#include <mutex>
#include <string>

#include "conformance_rig.h"
#include "rig/sim/serve/emulated_rig.h"

namespace rig::conformance {

class SimTableRig : public ConformanceRig {
 public:
  explicit SimTableRig(const sim::TurntableConfig& cfg = {}, uint64_t seed = 1)
      : table_(cfg, seed) {}

  std::string estop(bool asserted) override {
    std::lock_guard lk(m_);
    table_.set_estop(asserted);
    return "";
  }
  std::string interlock(bool closed) override {
    std::lock_guard lk(m_);
    table_.set_interlock(closed);
    return "";
  }
  AxisTruth truth(drivers::Axis a) override {
    std::lock_guard lk(m_);
    const int i = static_cast<int>(a);
    return {table_.true_angles_rad()[i], table_.turntable().true_rates(table_.now_s())[i]};
  }

 protected:
  sim::serve::SimTable table_;
  std::mutex m_;  ///< the emulator's lock on table_
};

}  // namespace rig::conformance
