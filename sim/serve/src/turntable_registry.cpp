#include "rig/sim/serve/turntable_registry.h"

#include "rig/base/input_error.h"
#include "rig/drivers/canopen_turntable.h"
#include "rig/sim/serve/canopen_serve.h"
#include "rig/sim/serve/modbus_slave.h"
#include "rig/sim/serve/scpi_serve.h"

namespace rig::sim::serve {

namespace {

class ModbusTable final : public EmulatedTurntable {
 public:
  ModbusTable(std::string_view spec, EmulatedTurntableContext& c)
      : slave_(c.table, c.table_mutex, c.sim_now_s, drivers::parse_turntable_spec(spec),
               SlaveOptions{c.word_order, 1}) {
    if (!c.faults.empty())
      throw InputError("--turntable-fault needs a canopen: or scpi- --turntable");
  }
  void start() override { slave_.start(); }
  void stop() override { slave_.stop(); }
  std::string summary() const override {
    return std::to_string(slave_.requests()) + " Modbus requests";
  }

 private:
  ModbusSlave slave_;
};

class CanopenTable final : public EmulatedTurntable {
 public:
  CanopenTable(std::string_view spec, EmulatedTurntableContext& c)
      : drives_(spec, c.imu_spec, c.imu_bus, c.table, c.table_mutex, c.sim_now_s, faults(c)) {}
  void start() override { drives_.start(); }
  void stop() override { drives_.stop(); }
  void poll(double t_s) override { drives_.poll(t_s); }
  std::string summary() const override { return drives_.summary(); }

 private:
  static std::vector<CanopenFault> faults(const EmulatedTurntableContext& c) {
    std::vector<CanopenFault> out;
    for (const auto& f : c.faults) out.push_back(parse_canopen_fault(f));
    return out;
  }
  CanopenServe drives_;
};

class ScpiTable final : public EmulatedTurntable {
 public:
  ScpiTable(std::string_view spec, EmulatedTurntableContext& c)
      : table_(spec, c.table, c.table_mutex, c.sim_now_s, faults(c)) {}
  void start() override { table_.start(); }
  void stop() override { table_.stop(); }
  void poll(double t_s) override { table_.poll(t_s); }
  std::string summary() const override { return table_.summary(); }

 private:
  static std::vector<ScpiFault> faults(const EmulatedTurntableContext& c) {
    std::vector<ScpiFault> out;
    for (const auto& f : c.faults) out.push_back(parse_scpi_fault(f));
    return out;
  }
  ScpiServe table_;
};

struct Emulator {
  std::string_view prefix;
  std::unique_ptr<EmulatedTurntable> (*open)(std::string_view spec, EmulatedTurntableContext& c);
};

template <class T>
std::unique_ptr<EmulatedTurntable> make(std::string_view spec, EmulatedTurntableContext& c) {
  return std::make_unique<T>(spec, c);
}

// One line per protocol, as in drivers/src/turntable_registry.cpp.
constexpr Emulator kEmulators[] = {
    {"modbus-tcp", make<ModbusTable>}, {"modbus-rtu", make<ModbusTable>},
    {"canopen", make<CanopenTable>},   {"scpi-tcp", make<ScpiTable>},
    {"scpi-serial", make<ScpiTable>},
};

}  // namespace

std::vector<std::string> emulated_turntable_prefixes() {
  std::vector<std::string> out;
  for (const auto& e : kEmulators) out.emplace_back(e.prefix);
  return out;
}

std::unique_ptr<EmulatedTurntable> open_emulated_turntable(std::string_view spec,
                                                           EmulatedTurntableContext ctx) {
  const std::string_view prefix = spec.substr(0, spec.find(':'));
  for (const auto& e : kEmulators)
    if (e.prefix == prefix) return e.open(spec, ctx);
  drivers::parse_turntable_spec(spec);  // names every form
  throw InputError("--turntable \"" + std::string(spec) + "\": unknown kind");
}

}  // namespace rig::sim::serve
