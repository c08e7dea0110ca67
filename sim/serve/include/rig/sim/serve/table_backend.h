// What the Modbus slave needs from an emulated turntable. SimTable
// (emulated_rig.h) puts the full emulator (rig::sim::Turntable) behind it.
// Not thread-safe: the owner serialises calls (ModbusSlave holds its mutex).
#pragma once

#include <array>
#include <cstdint>

namespace rig::sim::serve {

/// Answer to a motion command, as the register map reports it.
enum class Refusal : uint8_t {
  none,           ///< accepted
  bad_value,      ///< -> Modbus exception 03
  not_permitted,  ///< e-stop, interlock, watchdog or fault -> exception 04
};

struct AxisReading {
  uint16_t mode = 0;         ///< proto::mb::AxisModeCode in force
  double angle_rad = 0;      ///< reported angle, continuous (rad)
  double rate_rad_s = 0;     ///< reported rate (rad/s)
  uint16_t status_bits = 0;  ///< proto::mb::AxisStatusBit set
  uint16_t fault_code = 0;   ///< proto::mb::AxisFaultCode
};

class TableBackend {
 public:
  virtual ~TableBackend() = default;
  /// Moves simulated time forward to t_s (s).
  virtual void advance_to(double t_s) = 0;
  virtual double now_s() const = 0;
  virtual Refusal command_position(int axis, double target_rad, double speed_rad_s) = 0;
  virtual Refusal command_rate(int axis, double rate_rad_s) = 0;
  virtual void command_off(int axis) = 0;
  virtual Refusal set_limits(int axis, double max_rate_rad_s, double max_accel_rad_s2) = 0;
  /// Stops every axis; a non-zero fault code latches a fault on each.
  virtual void stop_all(uint16_t fault_code) = 0;
  virtual void clear_faults() = 0;
  virtual AxisReading axis(int axis) const = 0;
  virtual bool estop() const = 0;
  virtual bool interlock_closed() const = 0;
  virtual void set_estop(bool asserted) = 0;
  virtual void set_interlock(bool closed) = 0;
  /// True body attitude inputs for an IMU producer: angles (rad), rates (rad/s).
  virtual std::array<double, 3> true_angles_rad() const = 0;
};

}  // namespace rig::sim::serve
