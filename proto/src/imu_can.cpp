#include "rig/proto/imu_can.h"

#include <algorithm>

namespace rig::proto::imu {

std::array<CanFrame, kFramesPerSample> encode_sample(const WireSample& s, uint32_t base_id) {
  std::array<uint8_t, 32> b{};
  for (int i = 0; i < 3; ++i) {
    put_le32(b.data() + 4 * i, static_cast<uint32_t>(s.dtheta[i]));
    put_le32(b.data() + 12 + 4 * i, static_cast<uint32_t>(s.dv[i]));
  }
  put_le16(b.data() + 24, s.counter);
  put_le32(b.data() + 26, s.time_us);
  b[30] = s.status;
  b[31] = crc8_update(0, b.data(), 31);
  std::array<CanFrame, kFramesPerSample> out{};
  for (int k = 0; k < kFramesPerSample; ++k) {
    out[k].id = base_id + static_cast<uint32_t>(k);
    out[k].len = 8;
    std::copy_n(b.data() + 8 * k, 8, out[k].data.data());
  }
  return out;
}

CanFrame encode_health(const WireHealth& h, uint32_t base_id) {
  CanFrame f;
  f.id = base_id + kHealthOffset;
  f.len = 8;
  uint8_t* d = f.data.data();
  put_le16(d, h.counter);
  put_le16(d + 2, static_cast<uint16_t>(h.temperature_cC));
  put_le16(d + 4, h.rate_hz);
  d[6] = h.flags;
  d[7] = crc8_update(0, d, 7);
  return f;
}

namespace {
int32_t quantize_one(double x, double lsb, double& residual, bool& saturated) {
  const double want = x / lsb + residual;
  double q = std::nearbyint(want);
  constexpr double kMax = std::numeric_limits<int32_t>::max();
  constexpr double kMin = std::numeric_limits<int32_t>::min();
  if (!(q <= kMax && q >= kMin)) {  // also catches NaN
    saturated = true;
    q = std::isnan(want) ? 0.0 : std::clamp(q, kMin, kMax);
    residual = 0.0;
    return static_cast<int32_t>(q);
  }
  residual = want - q;
  return static_cast<int32_t>(q);
}
}  // namespace

void Quantizer::quantize(const double dtheta_rad[3], const double dv_mps[3], WireSample& out) {
  bool sat_g = false, sat_a = false;
  for (int i = 0; i < 3; ++i) {
    out.dtheta[i] = quantize_one(dtheta_rad[i], kDthetaLsbRad, res_theta_[i], sat_g);
    out.dv[i] = quantize_one(dv_mps[i], kDvLsbMps, res_v_[i], sat_a);
  }
  if (sat_g) out.status |= kGyroSaturated;
  if (sat_a) out.status |= kAccelSaturated;
}

std::string status_text(unsigned bits) {
  static const char* const kNames[8] = {"gyro fault",
                                        "accelerometer fault",
                                        "gyro saturated",
                                        "accelerometer saturated",
                                        "temperature outside the calibrated range",
                                        "clock not disciplined",
                                        "warm-up",
                                        "reserved bit 7"};
  std::string out;
  for (int b = 0; b < 8; ++b)
    if (bits & (1u << b)) {
      if (!out.empty()) out += ", ";
      out += kNames[b];
    }
  return out;
}

}  // namespace rig::proto::imu
