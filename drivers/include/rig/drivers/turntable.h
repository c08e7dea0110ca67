// The turntable as the daemon sees it. Implementations: ModbusTurntable
// (modbus_turntable.h) and CanopenTurntable (canopen_turntable.h, CiA 402),
// both a TurntableProtocol behind the one TurntableWorker
// (turntable_worker.h); open_turntable() (turntable_registry.h) picks one
// by the transport string's prefix.
//
// Threading: implementations own a worker thread that does every blocking
// exchange. Commands return at once and report through `Completion` on that
// thread; state() returns the latest polled snapshot without blocking, so
// an event loop may call everything here except connect().
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

namespace rig::drivers {

enum class Axis : int { outer = 0, middle = 1, inner = 2 };
inline constexpr int kNumAxes = 3;
inline constexpr std::array<Axis, kNumAxes> kAxes = {Axis::outer, Axis::middle, Axis::inner};
std::string_view axis_name(Axis a);

enum class AxisMode { off, position, rate };

/// Why an axis (or the table) is faulted, whatever the protocol. The raw
/// code and the protocol's own text sit beside it in AxisState.
enum class FaultCause {
  none,
  estop,            ///< stopped by the e-stop
  interlock,        ///< stopped because the door interlock opened
  limit,            ///< a travel or rate limit
  following_error,  ///< position error too large
  drive_fault,      ///< drive / amplifier fault
  link_lost,        ///< the drive stopped answering (e.g. CANopen heartbeat) or restarted
  watchdog,         ///< the table's communication watchdog lapsed (master went silent)
  other,
};
/// "estop", "interlock", "limit", "following_error", "drive_fault",
/// "link_lost", "watchdog", "other", "none".
std::string_view fault_cause_name(FaultCause c);
/// Faults rigd may clear by itself before a run (preflight): left by a
/// previous master's silence (watchdog) or a drive that answers again
/// (link_lost). Never an e-stop, an open interlock, a limit or a drive fault.
bool fault_clearable_by_preflight(FaultCause c);

struct AxisState {
  AxisMode mode = AxisMode::off;  ///< mode in force
  double angle_rad = 0;           ///< actual angle, continuous multi-turn (rad)
  double rate_rad_s = 0;          ///< actual rate (rad/s)
  bool in_position = false, moving = false, at_rate = false, homed = false, limit = false,
       fault = false;
  FaultCause fault_cause = FaultCause::none;  ///< set while `fault`
  uint16_t fault_code = 0;   ///< the protocol's raw code (Modbus fault code, CANopen EMCY); 0 none
  std::string fault_detail;  ///< the protocol's text for the fault; "" = none
  /// fault_detail, or the cause's name when the protocol gave no text.
  std::string fault_text() const;
};

struct TurntableState {
  bool connected = false;
  std::array<AxisState, kNumAxes> axis{};
  bool estop = false;            ///< table reports its e-stop asserted
  bool interlock_closed = true;  ///< table reports its interlock closed (safe)
  bool watchdog_lapsed = false;
  double table_time_s = 0;                            ///< the table's clock at the poll (s)
  std::chrono::steady_clock::time_point polled_at{};  ///< host time of the poll
  uint64_t polls = 0, errors = 0, reconnects = 0;
  std::string last_error;  ///< most recent link or command error ("" none)

  const AxisState& operator[](Axis a) const { return axis[static_cast<int>(a)]; }
};

/// Completion of a command: empty string = done, else the error text.
/// Called on the driver's thread; post it to your own loop.
using Completion = std::function<void(const std::string& error)>;

class Turntable {
 public:
  virtual ~Turntable() = default;

  /// Connects and checks identification; blocks up to the configured
  /// attempts with back-off. Throws DriverError naming the transport.
  /// After it returns the driver polls, refreshes the watchdog and
  /// reconnects by itself.
  virtual void connect() = 0;
  /// "vendor/model/protocol" of the connected table.
  virtual std::string identification() const = 0;
  virtual std::string describe() const = 0;

  /// Moves to `angle_rad` (continuous, multi-turn) at |speed_rad_s|.
  virtual void command_position(Axis a, double angle_rad, double speed_rad_s,
                                Completion done = {}) = 0;
  /// Turns at a constant signed rate (rad/s).
  virtual void command_rate(Axis a, double rate_rad_s, Completion done = {}) = 0;
  /// Decelerates to rest and switches the axis off.
  virtual void command_off(Axis a, Completion done = {}) = 0;
  /// Limits for later moves: rate (rad/s), acceleration (rad/s^2).
  virtual void set_limits(Axis a, double max_rate_rad_s, double max_accel_rad_s2,
                          Completion done = {}) = 0;
  /// Stops every axis at once: the stop goes on the wire within
  /// milliseconds even while a command waits on an axis that does not
  /// answer. That command and every command submitted before the stop fail
  /// ("cancelled by stop all"). `done` reports the stop: "" = sent (and,
  /// where the protocol answers, acknowledged), else why it failed (e.g.
  /// not connected).
  virtual void stop_all(Completion done = {}) = 0;
  /// Clears axis faults and a lapsed watchdog.
  virtual void clear_faults(Completion done = {}) = 0;

  /// Latest polled state; never blocks.
  virtual TurntableState state() const = 0;
  /// Called on the driver's thread after every poll.
  virtual void on_state(std::function<void(const TurntableState&)> cb) = 0;
  /// Changes the state poll period (wall time; 0 = back to back, as fast
  /// as the link answers), from any thread. CANopen: the SYNC period,
  /// never below CanopenOptions::sync_period.
  virtual void set_poll_period(std::chrono::microseconds period) = 0;
};

}  // namespace rig::drivers
