#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "rig/proto/imu_can.h"

using namespace rig::proto;
using namespace rig::proto::imu;

namespace {
constexpr double kDegPerHour = M_PI / 180.0 / 3600.0;
constexpr double kMicroG = 9.80665e-6;

WireSample make_sample(uint16_t counter, int32_t v = 1000) {
  WireSample s;
  s.dtheta = {v, -v, v / 2};
  s.dv = {-v * 3, v * 5, 7};
  s.counter = counter;
  s.time_us = 500u * counter;
  return s;
}

// Feeds frames and returns the delivered samples.
std::vector<Reading> feed(StreamDecoder& d, const std::vector<CanFrame>& frames) {
  std::vector<Reading> out;
  Reading r;
  for (const auto& f : frames)
    if (d.push(f, r) == FrameEvent::sample) out.push_back(r);
  return out;
}
void append(std::vector<CanFrame>& v, const WireSample& s) {
  for (const auto& f : encode_sample(s)) v.push_back(f);
}
}  // namespace

TEST(ImuCan, Crc8IsSmbusCheckValue) {
  const uint8_t msg[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  EXPECT_EQ(crc8_update(0, msg, 9), 0xF4);
}

TEST(ImuCan, ResolutionMeetsNavigationGradeAt2kHz) {
  const double dt_s = 1.0 / 2000.0;
  EXPECT_LT(kDthetaLsbRad, 0.001 * kDegPerHour * dt_s);
  EXPECT_LT(kDvLsbMps, 1.0 * kMicroG * dt_s);
}

TEST(ImuCan, ExtremeValuesRoundTrip) {
  // GIVEN samples at the limits of every field
  const int32_t kMin = std::numeric_limits<int32_t>::min(),
                kMax = std::numeric_limits<int32_t>::max();
  WireSample s;
  s.dtheta = {kMin, kMax, 0};
  s.dv = {kMax, -1, kMin};
  s.counter = 0xFFFF;
  s.time_us = 0xFFFFFFFF;
  s.status = 0xFF;
  // WHEN encoded and reassembled
  FrameAssembler a;
  FrameEvent ev = FrameEvent::none;
  for (const auto& f : encode_sample(s)) ev = a.push(f);
  // THEN every field is back unchanged
  ASSERT_EQ(ev, FrameEvent::sample);
  EXPECT_EQ(a.sample().dtheta, s.dtheta);
  EXPECT_EQ(a.sample().dv, s.dv);
  EXPECT_EQ(a.sample().counter, s.counter);
  EXPECT_EQ(a.sample().time_us, s.time_us);
  EXPECT_EQ(a.sample().status, s.status);
}

TEST(ImuCan, HealthFrameRoundTrip) {
  WireHealth h{1234, -4000, 2000, kWarmUp};
  FrameAssembler a;
  ASSERT_EQ(a.push(encode_health(h)), FrameEvent::health);
  EXPECT_EQ(a.health().counter, 1234);
  EXPECT_EQ(a.health().temperature_cC, -4000);
  EXPECT_EQ(a.health().rate_hz, 2000);
  EXPECT_EQ(a.health().flags, kWarmUp);
}

TEST(ImuCan, QuantizerKeepsSumsExactAndFlagsSaturation) {
  // GIVEN a 0.0013 deg/h rate and 0.7 ug at 2 kHz, well below one LSB per sample...
  const double dt = 1.0 / 2000.0;
  const double th[3] = {0.0013 * kDegPerHour * dt, 0.0, -1e-3};
  const double dv[3] = {0.7 * kMicroG * dt, 9.8 * dt, 0.0};
  Quantizer q;
  double sum_th = 0, sum_dv = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    WireSample w;
    q.quantize(th, dv, w);
    sum_th += w.dtheta[0] * kDthetaLsbRad;
    sum_dv += w.dv[0] * kDvLsbMps;
    EXPECT_EQ(w.status, 0);
  }
  // THEN the sums over 10 s agree to one LSB
  EXPECT_NEAR(sum_th, n * th[0], kDthetaLsbRad);
  EXPECT_NEAR(sum_dv, n * dv[0], kDvLsbMps);
  // AND an out-of-range increment is clipped and flagged
  const double big[3] = {1.0, 0, 0};
  WireSample w;
  q.quantize(big, dv, w);
  EXPECT_EQ(w.dtheta[0], std::numeric_limits<int32_t>::max());
  EXPECT_TRUE(w.status & kGyroSaturated);
}

TEST(ImuCan, DecoderDeliversSIAndUnwrapsTheClock) {
  StreamDecoder d;
  std::vector<CanFrame> frames;
  WireSample a = make_sample(1);
  a.time_us = 0xFFFFFF00u;
  WireSample b = make_sample(2);
  b.time_us = 0x00000100u;  // wrapped: +512 us
  append(frames, a);
  append(frames, b);
  const auto out = feed(d, frames);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_DOUBLE_EQ(out[0].dtheta_rad[0], 1000 * kDthetaLsbRad);
  EXPECT_DOUBLE_EQ(out[0].dv_mps[1], 5000 * kDvLsbMps);
  EXPECT_EQ(out[1].time_us - out[0].time_us, 512u);
  EXPECT_NEAR(out[1].t_s - out[0].t_s, 512e-6, 1e-12);
}

TEST(ImuCan, LossDuplicateAndReorderAreCounted) {
  // GIVEN counters 1 2 [3 lost] 4 4(dup) 6 5(late) 7
  StreamDecoder d;
  std::vector<CanFrame> frames;
  for (uint16_t c : {1, 2, 4, 4, 6, 5, 7}) append(frames, make_sample(c));
  const auto out = feed(d, frames);
  // THEN in-order samples are delivered; the duplicate and the late one are not
  ASSERT_EQ(out.size(), 5u);
  EXPECT_EQ(out[2].counter, 4);
  EXPECT_EQ(out[3].counter, 6);
  const auto& c = d.counters();
  EXPECT_EQ(c.samples, 5u);
  EXPECT_EQ(c.lost, 1u);  // 3 never came; 5 came late (moved to reordered)
  EXPECT_EQ(c.duplicates, 1u);
  EXPECT_EQ(c.reordered, 1u);
}

TEST(ImuCan, CounterWrapIsNotALoss) {
  StreamDecoder d;
  std::vector<CanFrame> frames;
  for (uint32_t c = 65530; c < 65545; ++c) append(frames, make_sample(static_cast<uint16_t>(c)));
  EXPECT_EQ(feed(d, frames).size(), 15u);
  EXPECT_EQ(d.counters().lost, 0u);
}

TEST(ImuCan, BadChecksumIsRejectedCountedAndNeverDecoded) {
  // GIVEN sample 2 with one flipped bit in frame 1
  StreamDecoder d;
  std::vector<CanFrame> frames;
  append(frames, make_sample(1));
  auto bad = encode_sample(make_sample(2, 77777));
  bad[1].data[3] ^= 0x10;
  for (const auto& f : bad) frames.push_back(f);
  append(frames, make_sample(3));
  // WHEN decoded
  const auto out = feed(d, frames);
  // THEN sample 2 is absent, counted as bad checksum, and as a loss
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].counter, 1);
  EXPECT_EQ(out[1].counter, 3);
  EXPECT_EQ(d.counters().bad_checksum, 1u);
  EXPECT_EQ(d.counters().lost, 1u);
  // AND a corrupt health frame is also rejected
  CanFrame h = encode_health({3, 2500, 2000, 0});
  h.data[2] ^= 1;
  Reading r;
  EXPECT_EQ(d.push(h, r), FrameEvent::bad_checksum);
  EXPECT_TRUE(std::isnan(d.temperature_c()));
}

TEST(ImuCan, MissingFrameDropsOnlyThatSample) {
  StreamDecoder d;
  std::vector<CanFrame> frames;
  append(frames, make_sample(1));
  auto s2 = encode_sample(make_sample(2));
  frames.push_back(s2[0]);
  frames.push_back(s2[1]);  // frames 2, 3 lost
  append(frames, make_sample(3));
  auto s4 = encode_sample(make_sample(4));
  frames.push_back(s4[0]);
  frames.push_back(s4[1]);
  frames.push_back(s4[3]);  // frame 2 lost
  append(frames, make_sample(5));
  const auto out = feed(d, frames);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[1].counter, 3);
  EXPECT_EQ(out[2].counter, 5);
  EXPECT_EQ(d.counters().incomplete, 2u);
  EXPECT_EQ(d.counters().lost, 2u);
}

TEST(ImuCan, ForeignAndMalformedFramesAreIgnored) {
  StreamDecoder d;
  Reading r;
  CanFrame other;
  other.id = 0x080;
  other.len = 8;
  EXPECT_EQ(d.push(other, r), FrameEvent::foreign);
  CanFrame ext = encode_sample(make_sample(1))[0];
  ext.flags = CanFrame::kExtended;
  EXPECT_EQ(d.push(ext, r), FrameEvent::foreign);
  CanFrame shortf = encode_sample(make_sample(1))[0];
  shortf.len = 4;
  EXPECT_EQ(d.push(shortf, r), FrameEvent::malformed);
  EXPECT_EQ(d.counters().foreign, 2u);
  EXPECT_EQ(d.counters().malformed, 1u);
}
