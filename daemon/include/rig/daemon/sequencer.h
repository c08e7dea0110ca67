// One calibration run on the event loop: preflight, then the plan's
// positions (static window, alignment) and rotations, each phase timed on
// sensor time (the IMU's sample timestamps, from ImuStream), then the
// end-of-run solve on a worker thread. Driver commands complete on the
// driver's thread and are posted back here; tick() is the control cycle.
#pragma once

#include <boost/asio/io_context.hpp>
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "rig/daemon/config.h"
#include "rig/daemon/imu_stream.h"
#include "rig/drivers/gpio.h"
#include "rig/drivers/safety.h"
#include "rig/drivers/turntable.h"
#include "rig/proto/plan.h"

namespace rig::daemon {

/// static_window ("static"): a position's noise window, before its alignment.
enum class Phase { preflight, move, settle, static_window, align, rotate, dwell, solve, done };
std::string_view phase_name(Phase p);

struct RigHandles {
  drivers::Turntable& table;
  ImuStream& stream;
};

class Sequencer : public std::enable_shared_from_this<Sequencer> {
 public:
  Sequencer(boost::asio::io_context& io, RigHandles rig, const Config& cfg, Plan plan,
            PlanConfig timing, std::string id, std::filesystem::path dir,
            std::function<void()> on_end);
  ~Sequencer();

  /// Creates the run directory and starts recording and the preflight.
  /// Throws InputError when the directory cannot be written.
  void start(const nlohmann::json& options);
  /// The control cycle: safety checks, then the phase's own progress.
  /// `trip` is the SafetyGuard's verdict on the GPIO lines and
  /// `trip_reason` its abort reason (SafetyGuard::reason()).
  void tick(drivers::SafetyTrip trip, const std::string& trip_reason = {});
  /// Stops the axes and ends the run as aborted with `reason` (idempotent).
  void abort(const std::string& reason);

  const std::string& id() const { return id_; }
  Phase phase() const { return phase_; }
  bool recording() const { return phase_ < Phase::solve; }
  bool done() const { return phase_ == Phase::done; }
  /// "running", "completed" or "aborted".
  const std::string& state() const { return state_; }
  const std::string& reason() const { return reason_; }
  int steps_total() const { return plan_.step_count(); }
  int step() const { return k_ + 1; }
  nlohmann::json status() const;
  /// One line for systemd STATUS= and logs.
  std::string status_line() const;
  /// Waits for the solver thread (daemon shutdown).
  void join();
  /// Files a safety trip's latency record (outcome.json "safety").
  /// Late ones (a stop that failed after its timeouts) amend the final outcome.json.
  void note_safety(const nlohmann::json& j);

 private:
  double sensor_now() const;
  void command_done(uint64_t gen, const std::string& err);
  bool table_settled() const;
  /// Sensor time from which the IMU is at rest: settled_t_ or its last turning sample.
  double rest_from_t() const;
  /// A settle of samples at rest since rest_from_t(); aborts when the IMU
  /// still turns kImuTurningAfterSettledS after the table said it stopped.
  bool imu_at_rest_since(double t);
  static constexpr double kImuTurningAfterSettledS = 30.0;
  void begin_position();
  /// After the settle: the static window, the alignment or the next position.
  void begin_windows();
  /// The alignment window from sensor time t.
  void begin_align(double t);
  void begin_rotation();
  /// The position after this one, or the end of the run.
  void next_position();
  void end_run(const std::string& state, const std::string& reason);
  void solve_worker();
  double eta_sensor_s() const;
  void check_safety(drivers::SafetyTrip trip, const std::string& trip_reason);
  /// Preflight: clears the latched faults rigd may clear (a lapsed watchdog,
  /// a drive back after a lost link), never an e-stop or an open interlock.
  void clear_latched_faults(const drivers::TurntableState& st);
  /// The preflight's clear of latched faults is not yet confirmed by two
  /// polls after it (false when there was none).
  bool clear_unconfirmed(const drivers::TurntableState& st) const;
  /// Adds `key` to outcome.json when the run's final one is already written.
  void amend_outcome(const std::string& key, const nlohmann::json& value);
  /// Writes outcome.json; on a full disk frees the run's reserve and tries
  /// again. Throws (InputError, filesystem_error) if it still cannot.
  void write_outcome(const nlohmann::json& oc);
  std::filesystem::path reserve_path() const { return dir_ / kReserveFile; }
  /// Space kept in the run directory while it records, for the outcome on
  /// a full disk (kReserveBytes; removed when the run ends).
  static constexpr const char* kReserveFile = ".outcome-reserve";
  static constexpr size_t kReserveBytes = 64 * 1024;
  void note_abort_stop(std::chrono::steady_clock::time_point asked,
                       std::chrono::steady_clock::time_point at, const std::string& err);

  boost::asio::io_context& io_;
  RigHandles rig_;
  Config cfg_;
  TimedPlan plan_;     ///< the plan's windows and rates resolved over timing
  PlanConfig timing_;  ///< plan-wide values as run (the plan's own over [plan] / start options)
  std::string id_;
  std::filesystem::path dir_;
  std::function<void()> on_end_;

  Phase phase_ = Phase::preflight;
  std::string state_ = "running", reason_;
  int k_ = 0;    ///< current step index (0-based)
  int pos_ = 0;  ///< current position index
  int rot_ = 0;  ///< current rotation index within the position
  std::array<double, 3> target_{};
  std::vector<int> moving_axes_;
  // Phase bookkeeping (sensor time, s).
  double phase_start_t_ = kNaN, until_t_ = kNaN, deadline_t_ = kNaN;
  /// Sensor time at which the table first reported the move or turn done (NaN: not yet).
  double settled_t_ = kNaN;
  double align_start_ = kNaN, rotate_start_ = kNaN, rotate_end_ = kNaN, static_start_ = kNaN;
  double run_t0_ = kNaN;
  uint64_t preflight_samples0_ = 0, preflight_gaps0_ = 0;
  double preflight_t0_ = kNaN;  ///< the newest sample's time when preflight_samples0_ was read
  uint64_t faulted0_ = 0, faulted_logged_ = 0;  ///< StreamHealth::faulted at the start, last logged
  uint64_t unfit0_ = 0;                         ///< StreamHealth::unfit at the start
  std::chrono::steady_clock::time_point faulted_logged_at_{};
  std::chrono::steady_clock::time_point preflight_wall0_{}, wall0_{};
  int pending_cmds_ = 0;
  uint64_t cmd_gen_ = 0;
  uint64_t polls_after_cmd_ = 0;
  std::string solve_note_;
  long peak_rss_kb_ = 0;
  std::thread solver_;
  nlohmann::json options_;
  nlohmann::json safety_;
  nlohmann::json abort_stop_;  ///< the abort's stop: acknowledged or failed (outcome.json)
  nlohmann::json outcome_;     ///< outcome.json as end_run() wrote it (a full disk may not keep it)
  nlohmann::json records_;     ///< acceptance and record keys after the solve (null before)
  nlohmann::json cleared_faults_;  ///< latched faults the preflight cleared (null = none)
  bool clearing_faults_ = false;
  std::string cmd_error_;  ///< a command failed: the run aborts with it after the next polls
  uint64_t cmd_error_polls_ = 0;
  std::chrono::steady_clock::time_point cmd_error_at_{};
  uint64_t cleared_at_polls_ = 0;
};

/// Resident set size of this process (kB).
long resident_kb();
}  // namespace rig::daemon
