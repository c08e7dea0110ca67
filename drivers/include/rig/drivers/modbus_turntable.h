// Turntable over Modbus TCP or RTU (libmodbus), register map
// proto/modbus-turntable.md. All libmodbus calls run on one worker thread.
#pragma once

#include <chrono>
#include <memory>

#include "rig/drivers/transport_spec.h"
#include "rig/drivers/turntable.h"
#include "rig/proto/word_codec.h"

namespace rig::drivers {

struct ModbusOptions {
  proto::WordOrder word_order = proto::WordOrder::high_first;
  int slave_id = 1;
  std::chrono::milliseconds response_timeout{250};  ///< per request
  std::chrono::milliseconds poll_period{50};  ///< state poll, watchdog refresh; 0 = back to back
  std::chrono::milliseconds watchdog_timeout{1000};  ///< written to the table; 0 = off
  int connect_attempts = 3;                          ///< by connect(); then forever in background
  std::chrono::milliseconds backoff_initial{100};
  std::chrono::milliseconds backoff_max{2000};
  int request_retries = 1;  ///< extra tries of a timed-out request
};

class ModbusTurntable final : public Turntable {
 public:
  ModbusTurntable(TurntableSpec spec, ModbusOptions opt = {});
  ~ModbusTurntable() override;

  void connect() override;
  std::string identification() const override;
  std::string describe() const override;
  void command_position(Axis a, double angle_rad, double speed_rad_s, Completion done) override;
  void command_rate(Axis a, double rate_rad_s, Completion done) override;
  void command_off(Axis a, Completion done) override;
  void set_limits(Axis a, double max_rate_rad_s, double max_accel_rad_s2, Completion done) override;
  void stop_all(Completion done) override;
  void clear_faults(Completion done) override;
  TurntableState state() const override;
  void on_state(std::function<void(const TurntableState&)> cb) override;
  void set_poll_period(std::chrono::microseconds period) override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rig::drivers
