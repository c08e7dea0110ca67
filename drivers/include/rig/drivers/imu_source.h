// The IMU as the daemon sees it: a stream of increments stamped with the
// IMU's own clock, with stream-health counters. Implementation: CanImuSource
// (rig-imu-can/1 frames, proto/imu-can.md, or any layout an IMU map
// describes, over any CanTransport), which can also capture the raw frames.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "rig/base/imu_sample.h"
#include "rig/drivers/can_transport.h"
#include "rig/proto/imu_decoder.h"

namespace rig::drivers {

/// One IMU sample as delivered.
struct ImuReading {
  ImuSample sample;      ///< t_s: IMU time (s); dtheta_b (rad), dv_b (m/s), body frame
  uint16_t counter = 0;  ///< wire sample counter
  uint8_t status = 0;    ///< proto::imu::StatusBit set
  std::chrono::steady_clock::time_point rx_time{};  ///< host time the closing frame was read
  /// A capture is on (ImuSource::set_capture) and a decoder replaying it
  /// delivers this sample too: the samples a run records beside its bus.log.
  bool captured = false;
};

/// Receives the raw frames of a capture (rigd's bus.log).
class FrameTap {
 public:
  virtual ~FrameTap() = default;
  /// A frame as received, stamped with the IMU time (us) of the newest
  /// sample decoded up to and including it (sensor time, not bus time).
  virtual void on_frame(uint64_t t_us, const CanFrame& f) noexcept = 0;
  /// The first captured sample was decoded: the tick offset a decoder
  /// replaying the capture needs (proto::imu::ImuDecoder::set_tick_offset).
  virtual void on_capture_start(uint64_t tick_offset) noexcept = 0;
};

class ImuSource {
 public:
  virtual ~ImuSource() = default;
  /// Waits up to `timeout` for samples; writes at most out.size() in order
  /// and returns how many (0 on timeout). Call from one thread. Throws
  /// DriverError when the link is down.
  virtual size_t read(std::span<ImuReading> out, std::chrono::milliseconds timeout) = 0;
  /// Counters so far; safe from any thread.
  virtual proto::imu::StreamCounters counters() const = 0;
  /// Last reported temperature (degC), NaN before the first health frame.
  virtual double temperature_c() const = 0;
  virtual std::string describe() const = 0;
  /// Starts a capture at the next sample boundary (nullptr: stops it).
  /// Call from the thread that reads. A source that cannot capture ignores it.
  virtual void set_capture(FrameTap* tap) { (void)tap; }
  /// The link's CanTransport::link_warning (empty: none, or no link now).
  /// Call from the thread that reads, or before reading starts.
  virtual std::string link_warning() const { return {}; }
};

/// How a source opened from a transport string gets its link back.
struct ImuReconnect {
  std::chrono::milliseconds backoff_initial{100};
  std::chrono::milliseconds backoff_max{2000};
  /// No frame at all for this long: the link is dead (a server gone without
  /// closing); drop it and reconnect. 0 = never.
  std::chrono::milliseconds silence{3000};
};

/// Decodes rig-imu-can/1 from a CAN transport. The per-frame path
/// allocates nothing and takes no lock.
class CanImuSource final : public ImuSource {
 public:
  /// On `t` for good: a link failure is reported by every read().
  explicit CanImuSource(std::unique_ptr<CanTransport> t,
                        proto::imu::ImuDecoder decoder = proto::imu::ImuDecoder());
  /// Opens `spec` and, when the link fails (closed, reset, silent), closes
  /// it and opens it again with back-off; read() throws DriverError ("...;
  /// reconnecting") while it is down.
  CanImuSource(std::string spec, proto::imu::ImuDecoder decoder, ImuReconnect rc);
  size_t read(std::span<ImuReading> out, std::chrono::milliseconds timeout) override;
  proto::imu::StreamCounters counters() const override;
  double temperature_c() const override { return temperature_c_.load(std::memory_order_relaxed); }
  std::string describe() const override { return what_; }
  std::string link_warning() const override {
    return transport_ ? transport_->link_warning() : std::string();
  }
  /// Links opened again after a failure.
  uint64_t reconnects() const { return reconnects_.load(std::memory_order_relaxed); }
  void set_capture(FrameTap* tap) override;

 private:
  void publish_counters();
  /// Link down: opens it again when the back-off allows, else waits up to
  /// `timeout` and throws.
  void reopen(std::chrono::milliseconds timeout);
  void drop(const std::string& why);
  std::unique_ptr<CanTransport> transport_;
  std::string spec_;  ///< "" = no reconnection
  std::string what_;
  ImuReconnect rc_;
  std::string down_why_;
  std::chrono::milliseconds backoff_{0};
  std::chrono::steady_clock::time_point retry_at_{}, last_frame_at_{};
  std::atomic<uint64_t> reconnects_{0};
  /// One decoded sample into out[n] (capture bookkeeping included).
  void deliver(const proto::imu::Reading& r, ImuReading& o,
               std::chrono::steady_clock::time_point now);
  proto::imu::ImuDecoder decoder_;
  bool pending_pop_ = false;  ///< the decoder holds more samples of the last frame
  bool at_boundary_ = false;  ///< the last frame pushed completed a sample
  enum class Capture : uint8_t { off, armed, on } capture_ = Capture::off;
  FrameTap* tap_ = nullptr;
  bool capture_started_ = false;  ///< on_capture_start sent
  int warmup_left_ = 0;
  uint64_t newest_us_ = 0;  ///< IMU time of the newest sample (us)
  std::array<CanFrame, 256> frames_{};
  size_t frames_len_ = 0, frames_pos_ = 0;  // frames read but not yet decoded
  static constexpr int kNumCounters = 12;
  std::array<std::atomic<uint64_t>, kNumCounters> counters_{};
  std::atomic<double> temperature_c_{std::numeric_limits<double>::quiet_NaN()};
};

/// Opens an IMU source from a CAN transport string; it reconnects by itself.
/// Throws InputError for a bad string, DriverError when the first connection fails.
std::unique_ptr<ImuSource> open_imu_source(
    std::string_view spec, proto::imu::ImuDecoder decoder = proto::imu::ImuDecoder(),
    ImuReconnect rc = {});

}  // namespace rig::drivers
