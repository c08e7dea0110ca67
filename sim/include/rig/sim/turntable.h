// Emulated three-axis turntable: per-axis modes (off / position / rate),
// analytic trapezoidal profiles, stop errors, encoder quantisation, flags
// and failure hooks. Runs on simulated time: advance_to() moves the clock,
// commands take effect at now(). See sim/README.md "Turntable".
#pragma once

#include <array>
#include <cstdint>
#include <limits>

#include "rig/base/motion_profile.h"
#include "rig/base/rotation.h"
#include "rig/base/table_axes.h"
#include "rig/base/units.h"
#include "rig/proto/run_format.h"
#include "rig/sim/normal_rng.h"

namespace rig::sim {

using base::Axis;  // outer = 0, middle = 1, inner = 2 (the order of table.csv)
using base::kNumAxes;

enum class AxisMode { off, position, rate };

enum class CommandStatus {
  ok,
  rejected_fault,  ///< the axis is faulted (inject_fault, soft limit) or e-stopped
  rejected_limit,  ///< the target lies outside the axis' soft limits
  rejected_value,  ///< not a finite number, or a non-positive rate/accel limit
};

/// Fault codes the emulator raises itself; inject_fault() takes any other
/// non-zero code.
inline constexpr int kFaultNone = 0;
inline constexpr int kFaultSoftLimit = 100;  ///< a rate-mode axis reached its soft limit
inline constexpr int kFaultEstop = 200;      ///< emergency stop

struct AxisLimits {
  double max_rate_radps = 20.0 * kDeg;    ///< drive's rate limit (rad/s)
  double max_accel_radps2 = 10.0 * kDeg;  ///< drive's acceleration limit (rad/s^2)
  bool soft_limited = false;              ///< false: slip rings, unlimited angle
  double min_angle_rad = -kPi;            ///< soft limits (rad), used when soft_limited
  double max_angle_rad = kPi;
  double in_position_window_rad = 1e-3 * kDeg;  ///< |reported - commanded| for in_position (rad)
  double settle_s = 1.0;                        ///< time at rest before in_position rises (s)
};

struct TurntableConfig {
  Geometry geometry = Geometry::horizontal;
  double base_azimuth_rad = 0.0;  ///< psi0 (rad)
  std::array<AxisLimits, kNumAxes> axes{};
  double stop_error_sigma_rad = 1.0 * kArcsec;  ///< 1-sigma of true - commanded at each stop (rad)
  double encoder_lsb_rad = 1e-4 * kDeg;         ///< reported-angle quantum (rad); 0 = none
  bool wrap_reported = false;             ///< report angles in [0, 2 pi) instead of continuous
  Vec3 initial_angle_rad = Vec3::Zero();  ///< commanded angles at t = 0, at rest (rad)
};

/// Flags and readings of one axis at now().
struct AxisStatus {
  AxisMode mode = AxisMode::off;
  double reported_rad = 0.0;    ///< encoder reading (rad; wrapped if configured)
  double target_rad = 0.0;      ///< commanded angle in position mode (rad, continuous)
  double rate_cmd_radps = 0.0;  ///< commanded rate in rate mode (rad/s)
  bool in_position = false;     ///< position mode, inside the window and settled
  bool moving = false;          ///< the true rate is not zero
  bool at_rate = false;         ///< rate mode and the commanded rate reached
  bool fault = false;
  bool stuck = false;
  int fault_code = kFaultNone;
};

class Turntable {
 public:
  /// The table starts at rest at cfg.initial_angle_rad (each axis with its
  /// own stop error) at time t0_s. `seed` drives the stop errors only.
  Turntable(const TurntableConfig& cfg, uint64_t seed, double t0_s = 0.0);

  double now() const { return now_s_; }
  /// Moves the clock to t_s (never backwards) and raises time-triggered
  /// faults (soft limit reached).
  void advance_to(double t_s);

  /// Position mode: move to `target_rad` (continuous angle: the sign of
  /// target - current sets the direction) at up to rate_radps / accel
  /// (0 = the axis limit; larger values are clamped to it).
  CommandStatus command_position(int axis, double target_rad, double rate_radps = 0.0,
                                 double accel_radps2 = 0.0);
  /// Rate mode: reach `rate_radps` at up to accel and keep it. On a
  /// soft-limited axis the axis brakes so as to stop at the limit, then faults.
  CommandStatus command_rate(int axis, double rate_radps, double accel_radps2 = 0.0);
  /// Off: the drive brakes to rest and holds.
  void command_off(int axis);

  // Failure hooks (reliability tests).
  /// Drive fault with `code` (non-zero): the axis brakes to rest, commands are rejected.
  void inject_fault(int axis, int code);
  void clear_fault(int axis);
  /// Jammed axis: stops dead where it is; commands are accepted but nothing moves and
  /// in_position never rises.
  void stick(int axis);
  void unstick(int axis);
  /// Emergency stop: every axis brakes to rest at its max accel, faults kFaultEstop.
  void estop();
  /// Clears the e-stop faults (axes stay at rest, mode off).
  void reset_estop();

  AxisStatus status(int axis) const;
  /// Time at which in_position rises if nothing else is commanded (s); +inf if never.
  double in_position_time(int axis) const;
  /// Commanded angle (position mode), continuous (rad).
  double target(int axis) const { return ax_[axis].target_rad; }

  /// Readings and truth at time t (t inside the retained history, see prune_before).
  Vec3 reported_angles(double t_s) const;  ///< encoder readings (rad)
  Vec3 true_angles(double t_s) const;      ///< true angles (rad)
  Vec3 true_rates(double t_s) const;       ///< true angle rates (rad/s)
  Mat3 C_bn(double t_s) const;             ///< true attitude, body to nav (ENU)
  const AxisTimeline& timeline(int axis) const { return ax_[axis].timeline; }
  const TurntableConfig& config() const { return cfg_; }
  /// Forgets trajectory history before t_s (queries must then use t >= t_s).
  void prune_before(double t_s) {
    for (auto& a : ax_) a.timeline.prune_before(t_s);
  }

 private:
  struct AxisState {
    AxisTimeline timeline;
    AxisMode mode = AxisMode::position;
    double target_rad = 0.0;
    double rate_cmd_radps = 0.0;
    double motion_end_s = 0.0;  ///< rest (position) or rate (rate) reached
    double limit_stop_s = std::numeric_limits<double>::infinity();  ///< rate mode into a soft limit
    int fault_code = kFaultNone;
    bool stuck = false;
  };
  void brake(int axis);
  double quantise(double angle_rad) const;
  double draw_stop_error() { return cfg_.stop_error_sigma_rad * rng_.normal(); }

  TurntableConfig cfg_;
  std::array<AxisState, kNumAxes> ax_{};
  double now_s_ = 0.0;
  bool estopped_ = false;
  NormalRng rng_;
};

}  // namespace rig::sim
