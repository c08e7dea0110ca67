// IMU over classic CAN, protocol rig-imu-can/1 (proto/imu-can.md, proto/imu.dbc).
//
// One IMU sample = four 8-byte frames sent back to back, identifiers
// base+0 .. base+3, then every `health_every` samples one health frame at
// base+4. All fields little-endian (DBC byte order "Intel").
//
//   base+0  IMU_DTHETA_XY  dtheta_x i32, dtheta_y i32       (LSB 2^-39 rad)
//   base+1  IMU_DTHETA_Z_DV_X  dtheta_z i32, dv_x i32       (LSB 2^-30 m/s)
//   base+2  IMU_DV_YZ      dv_y i32, dv_z i32
//   base+3  IMU_SAMPLE     counter u16, time_us u32, status u8, crc8 u8
//   base+4  IMU_HEALTH     counter u16, temperature i16 (0.01 degC), rate_hz u16,
//                          flags u8, crc8 u8
//
// crc8 of IMU_SAMPLE covers the 31 bytes before it, frames 0..3 in order;
// crc8 of IMU_HEALTH covers its bytes 0..6. CRC-8/SMBUS (poly 0x07, init 0,
// no reflection, no final xor); crc8("123456789") = 0xF4.
//
// The decode path (ImuStreamDecoder::push) allocates nothing, locks nothing
// and never throws.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>

#include "rig/proto/can_frame.h"

namespace rig::proto::imu {

inline constexpr uint32_t kDefaultBaseId = 0x100;
inline constexpr int kFramesPerSample = 4;
inline constexpr uint32_t kHealthOffset = 4;

inline constexpr double kDthetaLsbRad = 0x1p-39;  ///< 1.82e-12 rad: 0.00075 deg/h at 2 kHz
inline constexpr double kDvLsbMps = 0x1p-30;      ///< 9.31e-10 m/s: 0.19 ug at 2 kHz
inline constexpr double kTimeLsbS = 1e-6;         ///< IMU clock tick (s)
inline constexpr double kTemperatureLsbC = 0.01;  ///< degC

/// Per-sample status bits (IMU_SAMPLE.status).
enum StatusBit : uint8_t {
  kGyroFault = 1u << 0,
  kAccelFault = 1u << 1,
  kGyroSaturated = 1u << 2,  ///< an increment was clipped to the i32 range
  kAccelSaturated = 1u << 3,
  kTemperatureRange = 1u << 4,  ///< outside the calibrated temperature range
  kClockUnsynced = 1u << 5,     ///< IMU clock not disciplined
  kWarmUp = 1u << 6,            ///< start-up settling; data not for navigation
};

/// The bits that make a sample unfit for navigation, so for a calibration
/// (a fault, a clipped increment, warm-up). The temperature and clock bits
/// are the IMU's own conditions, not a verdict on the sample.
inline constexpr unsigned kStatusUnfit =
    kGyroFault | kAccelFault | kGyroSaturated | kAccelSaturated | kWarmUp;

/// Of them, those no motion explains: a fault or warm-up (rigd refuses to
/// start a run on them and warns while they come).
inline constexpr unsigned kStatusFaulted = kGyroFault | kAccelFault | kWarmUp;

/// "gyro fault, accelerometer saturated" (bit 7: "reserved bit 7").
std::string status_text(unsigned bits);

/// One sample as it is on the wire (integers, LSBs above).
struct WireSample {
  std::array<int32_t, 3> dtheta{};  ///< body x,y,z angle increment (kDthetaLsbRad)
  std::array<int32_t, 3> dv{};      ///< body x,y,z velocity increment (kDvLsbMps)
  uint16_t counter = 0;             ///< sample counter, +1 per sample, wraps
  uint32_t time_us = 0;             ///< IMU clock at the end of the interval (us), wraps
  uint8_t status = 0;               ///< StatusBit set
};

/// Health frame contents.
struct WireHealth {
  uint16_t counter = 0;        ///< counter of the latest sample sent
  int16_t temperature_cC = 0;  ///< IMU temperature (0.01 degC)
  uint16_t rate_hz = 0;        ///< nominal sample rate (Hz)
  uint8_t flags = 0;           ///< StatusBit set, latched since the last health frame
};

// ---- CRC-8/SMBUS, table driven -------------------------------------------------
namespace detail {
inline constexpr std::array<uint8_t, 256> make_crc8_table() {
  std::array<uint8_t, 256> t{};
  for (int i = 0; i < 256; ++i) {
    uint8_t c = static_cast<uint8_t>(i);
    for (int b = 0; b < 8; ++b) c = static_cast<uint8_t>((c & 0x80) ? (c << 1) ^ 0x07 : c << 1);
    t[static_cast<size_t>(i)] = c;
  }
  return t;
}
inline constexpr std::array<uint8_t, 256> kCrc8Table = make_crc8_table();
}  // namespace detail

inline constexpr uint8_t crc8_update(uint8_t crc, const uint8_t* p, size_t n) {
  for (size_t i = 0; i < n; ++i) crc = detail::kCrc8Table[crc ^ p[i]];
  return crc;
}

// ---- little-endian field helpers ------------------------------------------------
inline constexpr void put_le16(uint8_t* p, uint16_t v) {
  p[0] = static_cast<uint8_t>(v);
  p[1] = static_cast<uint8_t>(v >> 8);
}
inline constexpr void put_le32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
inline constexpr uint16_t get_le16(const uint8_t* p) {
  return static_cast<uint16_t>(p[0] | (p[1] << 8));
}
inline constexpr uint32_t get_le32(const uint8_t* p) {
  return uint32_t{p[0]} | (uint32_t{p[1]} << 8) | (uint32_t{p[2]} << 16) | (uint32_t{p[3]} << 24);
}

// ---- encode -------------------------------------------------------------------------

/// The four frames of one sample, CRC filled in.
std::array<CanFrame, kFramesPerSample> encode_sample(const WireSample& s,
                                                     uint32_t base_id = kDefaultBaseId);
/// The health frame, CRC filled in.
CanFrame encode_health(const WireHealth& h, uint32_t base_id = kDefaultBaseId);

/// Turns SI increments into wire integers, carrying the rounding residual
/// into the next sample so that sums (and so mean rates) stay exact to one
/// LSB over any length of time.
class Quantizer {
 public:
  /// dtheta_rad / dv_mps: body x,y,z increments (rad, m/s). Sets the
  /// saturation bits in `status` when clipping.
  void quantize(const double dtheta_rad[3], const double dv_mps[3], WireSample& out);
  void reset() { res_theta_ = {}, res_v_ = {}; }

 private:
  std::array<double, 3> res_theta_{}, res_v_{};
};

// ---- decode -------------------------------------------------------------------------

/// What one frame did.
enum class FrameEvent : uint8_t {
  none,          ///< absorbed (a sample is in progress) or nothing to report
  sample,        ///< a complete, checksum-valid sample is in `sample()`
  health,        ///< a valid health frame is in `health()`
  bad_checksum,  ///< a complete sample or health frame failed its CRC; dropped
  incomplete,    ///< frames of a sample were missing or out of order; partial dropped
  malformed,     ///< an IMU identifier with the wrong length or flags; dropped
  foreign,       ///< not an IMU identifier; ignored
};

/// Reassembles samples from frames. Frames of one sample must arrive in
/// identifier order (CAN arbitration and TCP both keep a node's order).
class FrameAssembler {
 public:
  explicit FrameAssembler(uint32_t base_id = kDefaultBaseId) : base_(base_id) {}

  FrameEvent push(const CanFrame& f) noexcept {
    const uint32_t k = f.id - base_;
    if (f.extended() || k > kHealthOffset) return FrameEvent::foreign;
    if (f.len != 8 || f.remote()) {
      next_ = 0;
      return FrameEvent::malformed;
    }
    if (k == kHealthOffset) return on_health(f);
    if (k != next_) {
      // A frame out of sequence: drop the partial sample. Frame 0 starts
      // a new one even so (a lost frame 3 must not cost the next sample).
      const bool had_partial = next_ != 0;
      next_ = 0;
      if (k != 0) return FrameEvent::incomplete;
      std::memcpy(buf_.data(), f.data.data(), 8);
      next_ = 1;
      return had_partial ? FrameEvent::incomplete : FrameEvent::none;
    }
    std::memcpy(buf_.data() + 8 * k, f.data.data(), 8);
    if (++next_ < kFramesPerSample) return FrameEvent::none;
    next_ = 0;
    const uint8_t* b = buf_.data();
    if (crc8_update(0, b, 31) != b[31]) return FrameEvent::bad_checksum;
    for (int i = 0; i < 3; ++i) {
      sample_.dtheta[i] = static_cast<int32_t>(get_le32(b + 4 * i));
      sample_.dv[i] = static_cast<int32_t>(get_le32(b + 12 + 4 * i));
    }
    sample_.counter = get_le16(b + 24);
    sample_.time_us = get_le32(b + 26);
    sample_.status = b[30];
    return FrameEvent::sample;
  }

  const WireSample& sample() const { return sample_; }
  const WireHealth& health() const { return health_; }
  void reset() { next_ = 0; }

 private:
  FrameEvent on_health(const CanFrame& f) noexcept {
    const uint8_t* d = f.data.data();
    if (crc8_update(0, d, 7) != d[7]) return FrameEvent::bad_checksum;
    health_.counter = get_le16(d);
    health_.temperature_cC = static_cast<int16_t>(get_le16(d + 2));
    health_.rate_hz = get_le16(d + 4);
    health_.flags = d[6];
    return FrameEvent::health;
  }

  uint32_t base_;
  uint32_t next_ = 0;  ///< index of the frame expected next (0 = none in progress)
  std::array<uint8_t, 32> buf_{};
  WireSample sample_{};
  WireHealth health_{};
};

/// What the sample counter says about a sample.
enum class SeqVerdict : uint8_t {
  in_order,   ///< next expected (or after a gap: `lost` grew)
  duplicate,  ///< a counter already seen recently; drop
  late,       ///< older than the newest one but not seen: it was reordered; drop
};

/// Sample-counter bookkeeping over a 64-sample window.
class Sequencer {
 public:
  struct Counts {
    uint64_t in_order = 0;  ///< samples accepted
    uint64_t lost = 0;      ///< counters never seen (a late arrival is moved to `reordered`)
    uint64_t duplicates = 0;
    uint64_t reordered = 0;  ///< samples that arrived after a newer one (dropped)
  };

  SeqVerdict push(uint16_t counter) noexcept {
    if (!started_) {
      started_ = true;
      newest_ = counter;
      seen_ = 1;
      ++c_.in_order;
      return SeqVerdict::in_order;
    }
    const auto diff = static_cast<int16_t>(static_cast<uint16_t>(counter - newest_));
    if (diff > 0) {
      c_.lost += static_cast<uint64_t>(diff - 1);
      seen_ = diff >= 64 ? 1 : (seen_ << diff) | 1;
      newest_ = counter;
      ++c_.in_order;
      return SeqVerdict::in_order;
    }
    const int back = -diff;  // 0 = same as newest
    if (back < 64) {
      const uint64_t bit = uint64_t{1} << back;
      if (seen_ & bit) {
        ++c_.duplicates;
        return SeqVerdict::duplicate;
      }
      seen_ |= bit;
      if (c_.lost > 0) --c_.lost;
      ++c_.reordered;
      return SeqVerdict::late;
    }
    // Far behind: the IMU restarted its counter. Resynchronise.
    newest_ = counter;
    seen_ = 1;
    ++c_.in_order;
    ++resyncs_;
    return SeqVerdict::in_order;
  }

  const Counts& counts() const { return c_; }
  uint64_t resyncs() const { return resyncs_; }

 private:
  bool started_ = false;
  uint16_t newest_ = 0;
  uint64_t seen_ = 0;  ///< bit i: counter newest_-i was seen
  Counts c_{};
  uint64_t resyncs_ = 0;
};

/// A decoded sample in SI, with the IMU's own time unwrapped to 64 bit.
struct Reading {
  double t_s = 0;                      ///< end of the interval, IMU time (s)
  std::array<double, 3> dtheta_rad{};  ///< body angle increment (rad)
  std::array<double, 3> dv_mps{};      ///< body velocity increment (m/s)
  uint64_t time_us = 0;                ///< unwrapped IMU clock (us)
  uint16_t counter = 0;                ///< wire sample counter
  uint8_t status = 0;                  ///< StatusBit set
};

/// Every counter of the IMU stream (all monotonic).
struct StreamCounters {
  uint64_t frames = 0;          ///< frames handed to the decoder
  uint64_t samples = 0;         ///< samples delivered
  uint64_t lost = 0;            ///< samples never received (counter gaps)
  uint64_t duplicates = 0;      ///< samples received twice (dropped)
  uint64_t reordered = 0;       ///< samples received late (dropped)
  uint64_t bad_checksum = 0;    ///< samples / health frames failing CRC (dropped, never decoded)
  uint64_t incomplete = 0;      ///< partial samples dropped (a frame missing)
  uint64_t malformed = 0;       ///< IMU ids with a wrong length or flags
  uint64_t foreign = 0;         ///< frames with other identifiers
  uint64_t health = 0;          ///< valid health frames
  uint64_t status_flagged = 0;  ///< delivered samples with a non-zero status
  uint64_t resyncs = 0;         ///< counter restarts
};

/// Frames in, SI samples out: assembler + sequencer + clock unwrap.
class StreamDecoder {
 public:
  explicit StreamDecoder(uint32_t base_id = kDefaultBaseId) : asm_(base_id) {}

  /// Returns FrameEvent::sample when `out` holds a new in-order sample.
  FrameEvent push(const CanFrame& f, Reading& out) noexcept {
    ++c_.frames;
    const FrameEvent ev = asm_.push(f);
    switch (ev) {
      case FrameEvent::sample:
        break;
      case FrameEvent::health:
        ++c_.health;
        temperature_c_ = asm_.health().temperature_cC * kTemperatureLsbC;
        rate_hz_ = asm_.health().rate_hz;
        return ev;
      case FrameEvent::bad_checksum:
        ++c_.bad_checksum;
        return ev;
      case FrameEvent::incomplete:
        ++c_.incomplete;
        return ev;
      case FrameEvent::malformed:
        ++c_.malformed;
        return ev;
      case FrameEvent::foreign:
        ++c_.foreign;
        return ev;
      case FrameEvent::none:
        return ev;
    }
    const WireSample& w = asm_.sample();
    const SeqVerdict v = seq_.push(w.counter);
    sync_seq_counts();
    if (v != SeqVerdict::in_order) return FrameEvent::none;
    if (!have_time_) {
      have_time_ = true;
      time_us_ = w.time_us;
    } else {
      time_us_ += static_cast<uint32_t>(w.time_us - last_raw_time_);
    }
    last_raw_time_ = w.time_us;
    out.time_us = time_us_ + tick_offset_;
    out.t_s = static_cast<double>(out.time_us) * kTimeLsbS;
    for (int i = 0; i < 3; ++i) {
      out.dtheta_rad[i] = w.dtheta[i] * kDthetaLsbRad;
      out.dv_mps[i] = w.dv[i] * kDvLsbMps;
    }
    out.counter = w.counter;
    out.status = w.status;
    ++c_.samples;
    if (w.status != 0) ++c_.status_flagged;
    return FrameEvent::sample;
  }

  const StreamCounters& counters() const { return c_; }
  double temperature_c() const {
    return temperature_c_;
  }                                              ///< last health frame (degC), NaN if none
  uint16_t rate_hz() const { return rate_hz_; }  ///< last health frame (Hz), 0 if none

  /// Capture and replay (rig/proto/imu_decoder.h). After a delivered sample:
  /// the offset (us) a fresh decoder, fed the frames of that sample and the
  /// ones after, needs (set_tick_offset) to stamp every sample as this one.
  uint64_t fresh_tick_offset() const { return time_us_ + tick_offset_ - last_raw_time_; }
  /// Added to every unwrapped IMU time (us) from now on.
  void set_tick_offset(uint64_t us) { tick_offset_ = us; }

 private:
  void sync_seq_counts() {
    const auto& s = seq_.counts();
    c_.lost = s.lost;
    c_.duplicates = s.duplicates;
    c_.reordered = s.reordered;
    c_.resyncs = seq_.resyncs();
  }

  FrameAssembler asm_;
  Sequencer seq_;
  StreamCounters c_{};
  bool have_time_ = false;
  uint32_t last_raw_time_ = 0;
  uint64_t time_us_ = 0;
  uint64_t tick_offset_ = 0;
  double temperature_c_ = std::numeric_limits<double>::quiet_NaN();
  uint16_t rate_hz_ = 0;
};

}  // namespace rig::proto::imu
