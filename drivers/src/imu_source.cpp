#include "rig/drivers/imu_source.h"

#include <thread>

#include "rig/drivers/error.h"

namespace rig::drivers {

using Clock = std::chrono::steady_clock;

CanImuSource::CanImuSource(std::unique_ptr<CanTransport> t, uint32_t base_id)
    : transport_(std::move(t)), what_(transport_->describe()), decoder_(base_id) {}

CanImuSource::CanImuSource(std::string spec, uint32_t base_id, ImuReconnect rc)
    : transport_(open_can(spec)),
      spec_(std::move(spec)),
      what_(transport_->describe()),
      rc_(rc),
      backoff_(rc.backoff_initial),
      last_frame_at_(Clock::now()),
      decoder_(base_id) {}

void CanImuSource::drop(const std::string& why) {
  transport_.reset();  // closes the socket (no CLOSE-WAIT left behind)
  frames_len_ = frames_pos_ = 0;
  down_why_ = why;
  retry_at_ = Clock::now() + backoff_;
  backoff_ = std::min(backoff_ * 2, rc_.backoff_max);
}

void CanImuSource::reopen(std::chrono::milliseconds timeout) {
  const auto now = Clock::now();
  if (now < retry_at_) {
    std::this_thread::sleep_for(std::min<Clock::duration>(retry_at_ - now, timeout));
    throw DriverError(down_why_ + "; reconnecting");
  }
  try {
    transport_ = open_can(spec_);
  } catch (const std::exception& e) {
    drop(e.what());
    throw DriverError(down_why_ + "; reconnecting");
  }
  backoff_ = rc_.backoff_initial;
  last_frame_at_ = Clock::now();
  reconnects_.fetch_add(1, std::memory_order_relaxed);
}

size_t CanImuSource::read(std::span<ImuReading> out, std::chrono::milliseconds timeout) {
  if (!transport_) reopen(timeout);
  size_t n = 0;
  bool waited = false;
  while (n < out.size()) {
    if (frames_pos_ == frames_len_) {
      // Block only while nothing is in hand; then take what is queued.
      const bool block = n == 0 && !waited;
      try {
        frames_len_ = transport_->receive(frames_, block ? timeout : std::chrono::milliseconds(0));
      } catch (const std::exception& e) {
        if (spec_.empty()) throw;
        drop(e.what());
        throw DriverError(down_why_ + "; reconnecting");
      }
      frames_pos_ = 0;
      waited = true;
      if (frames_len_ == 0) {
        if (!spec_.empty() && rc_.silence.count() > 0 &&
            Clock::now() - last_frame_at_ > rc_.silence) {
          drop(what_ + ": no frame for " + std::to_string(rc_.silence.count()) + " ms");
          throw DriverError(down_why_ + "; reconnecting");
        }
        break;
      }
      last_frame_at_ = Clock::now();
    }
    const auto now = Clock::now();
    proto::imu::Reading r;
    while (frames_pos_ < frames_len_ && n < out.size()) {
      if (decoder_.push(frames_[frames_pos_++], r) != proto::imu::FrameEvent::sample) continue;
      ImuReading& o = out[n++];
      o.sample.t_s = r.t_s;
      o.sample.dtheta_b = Vec3(r.dtheta_rad[0], r.dtheta_rad[1], r.dtheta_rad[2]);
      o.sample.dv_b = Vec3(r.dv_mps[0], r.dv_mps[1], r.dv_mps[2]);
      o.counter = r.counter;
      o.status = r.status;
      o.rx_time = now;
    }
  }
  publish_counters();
  return n;
}

void CanImuSource::publish_counters() {
  const auto& c = decoder_.counters();
  const uint64_t v[kNumCounters] = {c.frames,    c.samples,      c.lost,           c.duplicates,
                                    c.reordered, c.bad_checksum, c.incomplete,     c.malformed,
                                    c.foreign,   c.health,       c.status_flagged, c.resyncs};
  for (int i = 0; i < kNumCounters; ++i) counters_[i].store(v[i], std::memory_order_relaxed);
  temperature_c_.store(decoder_.temperature_c(), std::memory_order_relaxed);
}

proto::imu::StreamCounters CanImuSource::counters() const {
  uint64_t v[kNumCounters];
  for (int i = 0; i < kNumCounters; ++i) v[i] = counters_[i].load(std::memory_order_relaxed);
  proto::imu::StreamCounters c;
  c.frames = v[0], c.samples = v[1], c.lost = v[2], c.duplicates = v[3], c.reordered = v[4],
  c.bad_checksum = v[5], c.incomplete = v[6], c.malformed = v[7], c.foreign = v[8], c.health = v[9],
  c.status_flagged = v[10], c.resyncs = v[11];
  return c;
}

std::unique_ptr<ImuSource> open_imu_source(std::string_view spec, uint32_t base_id,
                                           ImuReconnect rc) {
  return std::make_unique<CanImuSource>(std::string(spec), base_id, rc);
}

}  // namespace rig::drivers
