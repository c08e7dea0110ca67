// The acquisition thread: reads the IMU source, and for every sample, on
// that one thread, feeds the live navigator and dwell fitter, updates the
// stream-health counters and appends the sample to the run being recorded.
// The per-sample path allocates nothing and takes no lock; the thread takes
// its mailbox (recording and step changes from the event loop) once per
// batch read. Once per batch it also records the IMU's temperature (from
// its health frames) into temperature.csv, at most once a sensor second.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "rig/calib/dwell_fit.h"
#include "rig/calib/navigator.h"
#include "rig/daemon/rest_level.h"
#include "rig/drivers/imu_source.h"
#include "rig/drivers/turntable.h"
#include "rig/proto/run_format.h"

namespace rig::daemon {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// The step the live navigator follows; times are sensor time (s), NaN =
/// not reached yet.
struct LiveStep {
  int step = 0;
  double align_start_s = kNaN;
  double rotate_start_s = kNaN;
  double dwell_start_s = kNaN;
  double dwell_s = 1.0;  ///< planned dwell length (s), the fit's time normaliser
};

/// Receive-to-update latency histogram: 1 us bins to 200 us, then 50 us
/// bins to 10 ms, then overflow. Single writer, relaxed atomics.
class LatencyHistogram {
 public:
  static constexpr int kFine = 200, kCoarse = 196, kBins = kFine + kCoarse + 1;
  void add(double us) noexcept {
    int b;
    if (!(us >= 0)) us = 0;
    if (us < kFine)
      b = static_cast<int>(us);
    else if (us < kFine + 50.0 * kCoarse)
      b = kFine + static_cast<int>((us - kFine) / 50.0);
    else
      b = kBins - 1;
    bins_[b].store(bins_[b].load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    n_.store(n_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    if (us > max_.load(std::memory_order_relaxed)) max_.store(us, std::memory_order_relaxed);
  }
  void reset() noexcept {
    for (auto& b : bins_) b.store(0, std::memory_order_relaxed);
    n_.store(0, std::memory_order_relaxed);
    max_.store(0, std::memory_order_relaxed);
  }
  /// Upper edge of the bin holding quantile q (us); 0 when empty.
  double quantile_us(double q) const;
  uint64_t count() const { return n_.load(std::memory_order_relaxed); }
  double max_us() const { return max_.load(std::memory_order_relaxed); }

 private:
  std::array<std::atomic<uint64_t>, kBins> bins_{};
  std::atomic<uint64_t> n_{0};
  std::atomic<double> max_{0};
};

struct StreamHealth {
  uint64_t samples = 0;  ///< delivered since the stream started
  uint64_t gaps = 0;     ///< sensor-time gaps (> 1.5 nominal periods) + samples lost on the wire
  uint64_t lost = 0;     ///< decoder: samples never received
  uint64_t bad = 0;      ///< decoder: bad checksum / incomplete / malformed
  unsigned status = 0;   ///< the newest sample's status bits (proto::imu::StatusBit)
  uint64_t unfit = 0;    ///< delivered samples flagged unfit (proto::imu::kStatusUnfit)
  uint64_t faulted = 0;  ///< of them, flagged a fault or warm-up (kStatusFaulted)
  unsigned faulted_bits = 0;  ///< the kStatusFaulted bits seen since the stream started
  double rate_hz = 0;         ///< samples per sensor second over the last window
  double wall_rate_hz = 0;    ///< samples per wall second over the last window
  double time_scale = 0;      ///< sensor seconds per wall second over the last window
  double last_t_s = kNaN;     ///< sensor time of the newest sample (s)
  double since_last_s = 0;    ///< wall time since it arrived (s)
  double latency_p50_us = 0;  ///< receive-to-update latency (us)
  double latency_p99_us = 0;
  double latency_max_us = 0;
  uint64_t latency_count = 0;
  std::string link_error;  ///< "" while the link is up
};

struct LiveFit {
  int step = 0;
  bool navigating = false;
  int dwell_samples = 0;
  Vec3 Y2 = Vec3::Constant(kNaN);  ///< live dwell velocity slope, ENU (m/s^2)
};

/// Turntable polls handed from the driver's thread to the acquisition
/// thread: single producer, single consumer, fixed size, no allocation.
class PollRing {
 public:
  struct Entry {
    int64_t polled_ns = 0;          ///< steady_clock at the poll (ns)
    Vec3 angle_rad = Vec3::Zero();  ///< outer, middle, inner as reported (rad)
  };
  static constexpr size_t kSize = 4096;
  /// Producer; drops the entry when the consumer is kSize behind.
  bool push(const Entry& e) noexcept {
    const size_t h = head_.load(std::memory_order_relaxed);
    if (h - tail_.load(std::memory_order_acquire) >= kSize) return false;
    buf_[h % kSize] = e;
    head_.store(h + 1, std::memory_order_release);
    return true;
  }
  /// Consumer.
  bool pop(Entry& e) noexcept {
    const size_t t = tail_.load(std::memory_order_relaxed);
    if (t == head_.load(std::memory_order_acquire)) return false;
    e = buf_[t % kSize];
    tail_.store(t + 1, std::memory_order_release);
    return true;
  }

 private:
  std::array<Entry, kSize> buf_{};
  std::atomic<size_t> head_{0}, tail_{0};
};

class ImuStream final : private drivers::FrameTap {
 public:
  ImuStream(drivers::ImuSource& src, double rate_hz, const Site& site);
  ~ImuStream();
  void start();
  void stop();

  // Mailbox, from any thread; the acquisition thread applies it at its next batch.
  /// Starts recording into `w` (with its bus.log when it captures: the
  /// source's frames from the next sample boundary on, and imu.csv then
  /// holds exactly the samples a replay of bus.log gives); `table` (may be null) gives table.csv
  /// rows: one per poll, stamped with the sensor time of the poll's instant (the newest sample's
  /// t_s less the wall time since the poll, times the measured time scale). Resets the latency
  /// histogram.
  void begin_recording(std::unique_ptr<RunWriter> w, drivers::Turntable* table);
  void set_step(const LiveStep& s);
  /// The samples in (from_s, to_s] (sensor time) are at rest: the table was
  /// not commanded to move then (the preflight). They teach the rest level
  /// as the steps' alignment and dwell windows do.
  void set_rest_window(double from_s, double to_s);
  void append_step(const StepWindow& w);
  /// A static window of the plan (static.csv), once it is over.
  void append_static(const StaticWindow& w);
  /// Flushes and closes the run; `done(error)` runs on the acquisition thread.
  void end_recording(std::function<void(const std::string&)> done);

  StreamHealth health() const;
  LiveFit live() const;
  /// Sensor seconds per wall second over the last window (0 before one).
  double time_scale() const { return time_scale_.load(std::memory_order_relaxed); }
  /// Sensor time of the newest sample (s); NaN before the first.
  double last_t() const { return last_t_.load(std::memory_order_acquire); }
  /// The samples delivered so far and the sensor time of the newest (NaN
  /// before the first), as one pair: a rate from two of them counts exactly
  /// the samples with t in (t0, t1], however fast they come in.
  std::pair<uint64_t, double> count_at() const;
  /// Sensor time of the newest sample up to last_t() whose rate says the IMU
  /// still turns (RestLevel, learnt from the run's alignment and dwell
  /// windows); -inf when none since the run began or before the level is known.
  double last_turning_t() const { return turning_t_.load(std::memory_order_relaxed); }
  /// That sample's angular rate (rad/s).
  double last_turning_rate_radps() const { return turning_rate_.load(std::memory_order_relaxed); }
  /// A write to the run failed ("" none).
  std::string storage_error() const;
  /// The sensor time of the sample being written when it failed (NaN: none).
  double storage_error_t_s() const;

 private:
  void run();
  void take_mailbox();
  void note_storage_error(const char* what, double t_s);
  void on_sample(const drivers::ImuReading& r, std::chrono::steady_clock::time_point now) noexcept;
  // drivers::FrameTap: the capture, on the acquisition thread.
  void on_frame(uint64_t t_us, const drivers::CanFrame& f) noexcept override;
  void on_capture_start(uint64_t tick_offset) noexcept override;

  drivers::ImuSource& src_;
  const double rate_hz_;
  Navigator nav_;
  QuadraticFitter fitter_;
  std::thread thread_;
  std::atomic<bool> stopping_{false};

  // Mailbox.
  mutable std::mutex mb_m_;
  std::atomic<bool> mb_pending_{false};
  std::unique_ptr<RunWriter> mb_writer_;
  drivers::Turntable* mb_table_ = nullptr;
  bool mb_begin_ = false;
  std::optional<LiveStep> mb_step_;
  std::optional<std::pair<double, double>> mb_rest_;
  std::vector<StepWindow> mb_steps_;
  std::vector<StaticWindow> mb_static_;
  std::function<void(const std::string&)> mb_end_;

  // Acquisition-thread state.
  std::unique_ptr<RunWriter> writer_;
  drivers::Turntable* table_ = nullptr;
  drivers::Turntable* subscribed_ = nullptr;  ///< the table whose on_state feeds polls_
  /// Shared with the driver's on_state callback, which may outlive us briefly.
  struct PollFeed {
    PollRing ring;
    std::atomic<bool> wanted{false};  ///< the driver thread pushes only while recording
    std::atomic<uint64_t> dropped{0};
  };
  std::shared_ptr<PollFeed> feed_ = std::make_shared<PollFeed>();
  int64_t newest_rx_ns_ = 0;  ///< wall arrival of the newest sample (acquisition thread)
  double table_last_t_ = -std::numeric_limits<double>::infinity();
  /// Sensor time of the last temperature.csv row.
  double temperature_last_t_ = -std::numeric_limits<double>::infinity();
  std::chrono::steady_clock::time_point last_flush_{};
  /// Sensor time of the last flush.
  double flushed_t_s_ = -std::numeric_limits<double>::infinity();
  /// A write failed (a full disk): nothing more is written until the run
  /// ends, so space freed for its outcome stays free.
  bool storage_failed_ = false;
  bool capturing_ = false;  ///< the run has a bus.log: imu.csv takes the captured samples only
  LiveStep step_;
  RestLevel rest_;
  ImuStatusRunner status_runner_;                 ///< imu_status.csv rows of the recording
  double rest_from_s_ = kNaN, rest_to_s_ = kNaN;  ///< set_rest_window()
  bool aligned_ = false;
  Vec3 sum_dtheta_ = Vec3::Zero(), sum_dv_ = Vec3::Zero();
  double sum_dt_ = 0;
  // The dwell's sums: the next step's alignment window when it is this dwell.
  Vec3 dwell_dtheta_ = Vec3::Zero(), dwell_dv_ = Vec3::Zero();
  double dwell_dt_ = 0;
  double t_prev_ = kNaN;
  double next_fit_t_ = 0;
  double win_t0_ = kNaN;
  std::chrono::steady_clock::time_point win_wall0_{};
  uint64_t win_n_ = 0;

  // Published.
  LatencyHistogram latency_;
  std::atomic<uint64_t> samples_{0}, gaps_{0};
  std::atomic<double> rate_hz_meas_{0}, wall_rate_hz_{0}, time_scale_{0}, last_t_{kNaN};
  std::atomic<double> turning_t_{-std::numeric_limits<double>::infinity()}, turning_rate_{0};
  std::atomic<uint64_t> count_seq_{0};  ///< odd while samples_ and last_t_ change
  std::atomic<unsigned> status_{0}, faulted_bits_{0};
  std::atomic<uint64_t> unfit_{0}, faulted_{0};
  std::atomic<int64_t> last_rx_ns_{0};
  std::atomic<int> live_step_{0}, dwell_n_{0};
  std::atomic<bool> navigating_{false};
  std::array<std::atomic<double>, 3> y2_{kNaN, kNaN, kNaN};
  mutable std::mutex err_m_;
  std::string link_error_, storage_error_;
  double storage_error_t_s_ = kNaN;
};

}  // namespace rig::daemon
