#include "rig/daemon/imu_stream.h"

#include <spdlog/spdlog.h>

#include "rig/calib/alignment.h"
#include "rig/drivers/error.h"
#include "rig/proto/imu_can.h"

namespace rig::daemon {

using Clock = std::chrono::steady_clock;
constexpr auto kIdleBatch = std::chrono::milliseconds(20);

namespace {
// The recording reaches the disk at least this often, in wall time and in
// sensor time (an emulator at a time scale runs the sensor clock faster):
// a kill loses at most the newer part.
constexpr auto kFlushWall = std::chrono::milliseconds(250);
constexpr double kFlushSensorS = 0.5;
/// temperature.csv: a row per this much sensor time (health frames come at 10 Hz).
constexpr double kTemperaturePeriodS = 1.0;

int64_t ns_of(Clock::time_point t) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
}
}  // namespace

double LatencyHistogram::quantile_us(double q) const {
  const uint64_t n = count();
  if (n == 0) return 0;
  const auto target = static_cast<uint64_t>(std::ceil(q * static_cast<double>(n)));
  uint64_t acc = 0;
  for (int b = 0; b < kBins; ++b) {
    acc += bins_[b].load(std::memory_order_relaxed);
    if (acc >= target) {
      if (b < kFine) return b + 1.0;
      if (b < kBins - 1) return kFine + 50.0 * (b - kFine + 1);
      return max_us();
    }
  }
  return max_us();
}

ImuStream::ImuStream(drivers::ImuSource& src, double rate_hz, const Site& site)
    : src_(src), rate_hz_(rate_hz), nav_(NavigatorConfig{site, true, true, PositionMode::fixed}) {}

ImuStream::~ImuStream() {
  stop();
  if (subscribed_) subscribed_->on_state(nullptr);
}

void ImuStream::start() {
  stopping_ = false;
  thread_ = std::thread([this] { run(); });
}

void ImuStream::stop() {
  stopping_ = true;
  if (thread_.joinable()) thread_.join();
}

void ImuStream::begin_recording(std::unique_ptr<RunWriter> w, drivers::Turntable* table) {
  if (table && table != subscribed_) {
    // Every poll, on the driver's thread, into the ring (no lock, no allocation).
    table->on_state([feed = feed_](const drivers::TurntableState& st) {
      if (!feed->wanted.load(std::memory_order_acquire)) return;
      PollRing::Entry e;
      e.polled_ns = ns_of(st.polled_at);
      e.angle_rad = Vec3(st.axis[0].angle_rad, st.axis[1].angle_rad, st.axis[2].angle_rad);
      if (!feed->ring.push(e)) feed->dropped.fetch_add(1, std::memory_order_relaxed);
    });
    subscribed_ = table;
  }
  {
    std::lock_guard lk(err_m_);
    storage_error_.clear();  // the last run's: this one writes to a new directory
    storage_error_t_s_ = kNaN;
  }
  std::lock_guard lk(mb_m_);
  mb_writer_ = std::move(w);
  mb_table_ = table;
  mb_begin_ = true;
  mb_pending_ = true;
}

void ImuStream::set_step(const LiveStep& s) {
  std::lock_guard lk(mb_m_);
  mb_step_ = s;
  mb_pending_ = true;
}

void ImuStream::set_rest_window(double from_s, double to_s) {
  std::lock_guard lk(mb_m_);
  mb_rest_ = {from_s, to_s};
  mb_pending_ = true;
}

void ImuStream::append_step(const StepWindow& w) {
  std::lock_guard lk(mb_m_);
  mb_steps_.push_back(w);
  mb_pending_ = true;
}

void ImuStream::append_static(const StaticWindow& w) {
  std::lock_guard lk(mb_m_);
  mb_static_.push_back(w);
  mb_pending_ = true;
}

void ImuStream::end_recording(std::function<void(const std::string&)> done) {
  std::lock_guard lk(mb_m_);
  mb_end_ = std::move(done);
  mb_pending_ = true;
}

std::string ImuStream::storage_error() const {
  std::lock_guard lk(err_m_);
  return storage_error_;
}

double ImuStream::storage_error_t_s() const {
  std::lock_guard lk(err_m_);
  return storage_error_t_s_;
}

StreamHealth ImuStream::health() const {
  StreamHealth h;
  h.samples = samples_.load();
  h.status = status_.load();
  h.unfit = unfit_.load();
  h.faulted = faulted_.load();
  h.faulted_bits = faulted_bits_.load();
  const auto c = src_.counters();
  h.lost = c.lost;
  h.bad = c.bad_checksum + c.incomplete + c.malformed;
  h.gaps = gaps_.load() + c.lost;
  h.rate_hz = rate_hz_meas_.load();
  h.wall_rate_hz = wall_rate_hz_.load();
  h.time_scale = time_scale_.load();
  h.last_t_s = last_t_.load();
  const int64_t rx = last_rx_ns_.load();
  h.since_last_s = rx == 0 ? 1e9 : 1e-9 * static_cast<double>(ns_of(Clock::now()) - rx);
  h.latency_p50_us = latency_.quantile_us(0.50);
  h.latency_p99_us = latency_.quantile_us(0.99);
  h.latency_max_us = latency_.max_us();
  h.latency_count = latency_.count();
  std::lock_guard lk(err_m_);
  h.link_error = link_error_;
  return h;
}

std::pair<uint64_t, double> ImuStream::count_at() const {
  for (;;) {
    const uint64_t seq = count_seq_.load(std::memory_order_acquire);
    const uint64_t n = samples_.load(std::memory_order_relaxed);
    const double t = last_t_.load(std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_acquire);
    if ((seq & 1) == 0 && count_seq_.load(std::memory_order_relaxed) == seq) return {n, t};
  }
}

LiveFit ImuStream::live() const {
  LiveFit f;
  f.step = live_step_.load();
  f.navigating = navigating_.load();
  f.dwell_samples = dwell_n_.load();
  for (int i = 0; i < 3; ++i) f.Y2[i] = y2_[i].load();
  return f;
}

void ImuStream::take_mailbox() {
  std::function<void(const std::string&)> end;
  {
    std::lock_guard lk(mb_m_);
    mb_pending_ = false;
    if (mb_begin_) {
      writer_ = std::move(mb_writer_);
      table_ = mb_table_;
      table_last_t_ = -std::numeric_limits<double>::infinity();
      temperature_last_t_ = -std::numeric_limits<double>::infinity();
      for (PollRing::Entry e; feed_->ring.pop(e);) {
      }  // polls from before this run
      feed_->wanted.store(table_ != nullptr, std::memory_order_release);
      mb_begin_ = false;
      step_ = LiveStep{};  // the new run's step 1 is a new step
      aligned_ = false;
      rest_.reset();  // each run learns its own (a replay gives the same windows)
      rest_from_s_ = rest_to_s_ = kNaN;
      turning_t_.store(-std::numeric_limits<double>::infinity(), std::memory_order_relaxed);
      latency_.reset();
      last_flush_ = Clock::now();
      flushed_t_s_ = -std::numeric_limits<double>::infinity();
      storage_failed_ = false;
      status_runner_ = ImuStatusRunner{};
      capturing_ = writer_ && writer_->capturing();
      src_.set_capture(capturing_ ? this : nullptr);
    }
    if (mb_rest_) {
      std::tie(rest_from_s_, rest_to_s_) = *mb_rest_;
      mb_rest_.reset();
    }
    if (mb_step_) {
      const bool new_step = mb_step_->step != step_.step;
      if (new_step) {
        const double prev_dwell = step_.dwell_start_s;
        aligned_ = false;
        sum_dtheta_.setZero();
        sum_dv_.setZero();
        sum_dt_ = 0;
        if (std::abs(mb_step_->align_start_s - prev_dwell) < 1e-9) {
          sum_dtheta_ = dwell_dtheta_;
          sum_dv_ = dwell_dv_;
          sum_dt_ = dwell_dt_;
        }
        dwell_dtheta_.setZero();
        dwell_dv_.setZero();
        dwell_dt_ = 0;
        navigating_ = false;
        dwell_n_ = 0;
        for (auto& y : y2_) y = kNaN;
      } else if (std::isfinite(step_.dwell_start_s) &&
                 mb_step_->dwell_start_s != step_.dwell_start_s) {
        // The dwell starts later than first said (the IMU still turned):
        // its sums start over with it.
        dwell_dtheta_.setZero();
        dwell_dv_.setZero();
        dwell_dt_ = 0;
        dwell_n_ = 0;
      }
      step_ = *mb_step_;
      mb_step_.reset();
      live_step_ = step_.step;
      fitter_.reset(step_.dwell_s);
      next_fit_t_ = 0;
    }
    if (writer_ && (!mb_steps_.empty() || !mb_static_.empty())) {
      for (const auto& w : mb_steps_) writer_->append_step(w);
      for (const auto& w : mb_static_) writer_->append_static(w);
      writer_->flush();  // a step is worth a write of its own
    }
    mb_steps_.clear();
    mb_static_.clear();
    end = std::move(mb_end_);
    mb_end_ = nullptr;
  }
  if (end) {
    std::string err;
    if (capturing_) src_.set_capture(nullptr);
    capturing_ = false;
    try {
      if (ImuStatusRun open; writer_ && !storage_failed_ && status_runner_.finish(open))
        writer_->append_imu_status(open);  // the samples flagged up to the end
      if (writer_) writer_->close();
    } catch (const std::exception& e) {
      err = e.what();
    }
    writer_.reset();
    table_ = nullptr;
    feed_->wanted.store(false, std::memory_order_release);
    end(err);
  }
}

void ImuStream::on_sample(const drivers::ImuReading& r, Clock::time_point now) noexcept {
  const ImuSample& s = r.sample;
  const double nominal = 1.0 / rate_hz_;
  double dt = std::isnan(t_prev_) ? nominal : s.t_s - t_prev_;
  if (!std::isnan(t_prev_) && dt > 1.5 * nominal)
    gaps_.store(gaps_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  if (dt < 0) {
    // The IMU's clock started over (it restarted; its link reconnected):
    // measure rate and time scale afresh.
    gaps_.store(gaps_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    win_t0_ = kNaN;
    dt = nominal;
  }
  t_prev_ = s.t_s;

  if (writer_ && !storage_failed_ && (!capturing_ || r.captured)) {
    try {
      writer_->append_imu(s);  // into a reserved buffer: no allocation
      if (ImuStatusRun ended; status_runner_.add(s.t_s, r.status, ended))
        writer_->append_imu_status(ended);          // a row per change of the flags, not per sample
      if (s.t_s - flushed_t_s_ >= kFlushSensorS) {  // a write every kFlushSensorS, not per sample
        writer_->flush();
        flushed_t_s_ = s.t_s;
        last_flush_ = now;
      }
    } catch (const std::exception& e) {
      note_storage_error(e.what(), s.t_s);
    }
  }

  // Live step: coarse alignment on the static window, then navigate and fit.
  const double t = s.t_s;
  const double rate_radps = s.dtheta_b.norm() / dt;
  const bool turning = rest_.turning(rate_radps);
  if (turning) {
    turning_rate_.store(rate_radps, std::memory_order_relaxed);
    turning_t_.store(t, std::memory_order_relaxed);
  }
  if (t > rest_from_s_ && t <= rest_to_s_ && !turning) rest_.add_rest(rate_radps);
  if (step_.step > 0) {
    if (!aligned_) {
      if (t > step_.align_start_s && !(t > step_.rotate_start_s)) {
        if (!turning) rest_.add_rest(rate_radps);
        sum_dtheta_ += s.dtheta_b;
        sum_dv_ += s.dv_b;
        sum_dt_ += dt;
      } else if (t > step_.rotate_start_s && sum_dt_ > 0) {
        const Vec3 f_b = sum_dv_ / sum_dt_, w_b = sum_dtheta_ / sum_dt_;
        const Vec3 up = f_b.normalized(), east = w_b.cross(f_b).normalized();
        if (east.allFinite() && up.allFinite()) {
          Mat3 C_bn;  // rows: E, N, U in body (body to nav)
          C_bn.row(0) = east.transpose();
          C_bn.row(1) = up.cross(east).transpose();
          C_bn.row(2) = up.transpose();
          nav_.start(C_bn);
          aligned_ = true;
          navigating_.store(true, std::memory_order_relaxed);
        }
      }
    }
    if (aligned_) {
      nav_.update(s.dtheta_b, s.dv_b, dt);
      if (t > step_.dwell_start_s) {
        if (!turning) rest_.add_rest(rate_radps);
        const double tau = t - step_.dwell_start_s;
        dwell_dtheta_ += s.dtheta_b;
        dwell_dv_ += s.dv_b;
        dwell_dt_ += dt;
        fitter_.add(tau, nav_.v_n());
        dwell_n_.store(fitter_.count(), std::memory_order_relaxed);
        if (tau >= next_fit_t_ && fitter_.count() >= 4) {
          const DwellFit f = fitter_.solve();
          for (int i = 0; i < 3; ++i) y2_[i].store(f.axis[i].Y2, std::memory_order_relaxed);
          next_fit_t_ = tau + 1.0;
        }
      }
    }
  }

  // Health. The count and the newest time change under a sequence number
  // (odd while they do): count_at() reads them as one pair.
  const uint64_t seq = count_seq_.load(std::memory_order_relaxed);
  count_seq_.store(seq + 1, std::memory_order_relaxed);
  std::atomic_thread_fence(std::memory_order_release);
  samples_.store(samples_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  status_.store(r.status, std::memory_order_relaxed);
  if (r.status & proto::imu::kStatusUnfit) {  // rare: stores only for a flagged sample
    unfit_.store(unfit_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    if (const unsigned f = r.status & proto::imu::kStatusFaulted) {
      faulted_.store(faulted_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
      faulted_bits_.store(faulted_bits_.load(std::memory_order_relaxed) | f,
                          std::memory_order_relaxed);
    }
  }
  last_t_.store(t, std::memory_order_release);  // after turning_t_: last_turning_t() is as new
  count_seq_.store(seq + 2, std::memory_order_release);
  last_rx_ns_.store(ns_of(now), std::memory_order_relaxed);
  newest_rx_ns_ = ns_of(r.rx_time);
  if (std::isnan(win_t0_)) {
    win_t0_ = t;
    win_wall0_ = now;
    win_n_ = 0;
  } else {
    ++win_n_;
    const double span = t - win_t0_;
    const double wall = std::chrono::duration<double>(now - win_wall0_).count();
    // A sensor second; idle also a quarter of a wall second: the samples
    // of a batch share their read's time (idle reads are kIdleBatch apart).
    if (span >= 1.0 && (writer_ || wall >= 0.25)) {
      rate_hz_meas_.store(static_cast<double>(win_n_) / span, std::memory_order_relaxed);
      wall_rate_hz_.store(static_cast<double>(win_n_) / wall, std::memory_order_relaxed);
      time_scale_.store(span / wall, std::memory_order_relaxed);
      win_t0_ = t;
      win_wall0_ = now;
      win_n_ = 0;
    }
  }
  const auto done = Clock::now();
  latency_.add(1e-3 * static_cast<double>(ns_of(done) - ns_of(r.rx_time)));
}

void ImuStream::run() {
  std::array<drivers::ImuReading, 256> buf{};
  size_t n = 0;
  while (!stopping_.load(std::memory_order_relaxed)) {
    // Idle (no run), the samples only feed the health counters: take them
    // a batch at a time rather than waking for each, unless the last read
    // filled the buffer (a fast stream: more is waiting). A run's samples
    // are read as they come, for the live navigation's latency.
    if (!writer_ && n < buf.size() && !mb_pending_.load(std::memory_order_acquire))
      std::this_thread::sleep_for(kIdleBatch);
    if (mb_pending_.load(std::memory_order_acquire)) take_mailbox();
    n = 0;
    try {
      n = src_.read(buf, std::chrono::milliseconds(50));
      if (n > 0) {
        std::lock_guard lk(err_m_);  // once per batch
        link_error_.clear();
      }
    } catch (const std::exception& e) {
      {
        std::lock_guard lk(err_m_);
        if (link_error_.empty()) spdlog::error("IMU: {}", e.what());
        link_error_ = e.what();
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      continue;
    }
    const auto now = Clock::now();
    for (size_t i = 0; i < n; ++i) on_sample(buf[i], now);
    if (!writer_ || storage_failed_) continue;
    try {
      // Table rows: every poll since the last batch, each stamped with the
      // sensor time of its instant, mapped through the newest sample.
      if (table_ && n > 0) {
        const double scale = time_scale_.load(std::memory_order_relaxed);
        const double k = scale > 0 ? scale : 1.0;  // sensor s per wall s
        for (PollRing::Entry e; feed_->ring.pop(e);) {
          const double t = std::min(
              t_prev_, t_prev_ - k * 1e-9 * static_cast<double>(newest_rx_ns_ - e.polled_ns));
          if (!(t > table_last_t_)) continue;  // two polls on one sensor instant: keep the first
          table_last_t_ = t;
          writer_->append_table(t, e.angle_rad);
        }
      }
      // The IMU's temperature at the newest sample (its last health frame).
      const double temp_c = src_.temperature_c();
      if (n > 0 && std::isfinite(temp_c) && t_prev_ - temperature_last_t_ >= kTemperaturePeriodS) {
        writer_->append_temperature(t_prev_, temp_c);
        temperature_last_t_ = t_prev_;
      }
      if (now - last_flush_ >= kFlushWall) {
        writer_->flush();
        last_flush_ = now;
        flushed_t_s_ = t_prev_;
      }
    } catch (const std::exception& e) {
      note_storage_error(e.what(), t_prev_);
    }
  }
}

void ImuStream::on_frame(uint64_t t_us, const drivers::CanFrame& f) noexcept {
  if (!writer_ || storage_failed_) return;
  try {
    writer_->append_frame(t_us, f);  // into a reserved buffer: no allocation
  } catch (const std::exception& e) {
    note_storage_error(e.what(), 1e-6 * static_cast<double>(t_us));
  }
}

void ImuStream::on_capture_start(uint64_t tick_offset) noexcept {
  if (!writer_ || storage_failed_) return;
  try {
    writer_->set_capture_tick_offset(tick_offset);  // once per run: run.json rewritten
  } catch (const std::exception& e) {
    note_storage_error(e.what(), t_prev_);
  }
}

void ImuStream::note_storage_error(const char* what, double t_s) {
  storage_failed_ = true;
  std::lock_guard lk(err_m_);
  if (!storage_error_.empty()) return;
  storage_error_ = what;
  storage_error_t_s_ = t_s;
}

}  // namespace rig::daemon
