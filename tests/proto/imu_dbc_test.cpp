// An IMU described by a DBC + map (rig/proto/imu_dbc.h): our own layout
// through the DBC path against the built-in decoder, the two foreign
// example layouts (tests/data/dbc/), and bad maps and frames.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <numbers>
#include <random>
#include <vector>

#include "rig/base/input_error.h"
#include "rig/proto/imu_dbc.h"

using namespace rig::proto;
using namespace rig::proto::imu;

namespace {
const std::string kData = RIG_TEST_DATA_DIR "/dbc/";

// Big-endian (Motorola) field writer, bit by bit from the DBC convention.
void put_motorola(uint8_t* d, unsigned start, unsigned len, uint64_t v) {
  unsigned pos = start;
  for (unsigned i = 0; i < len; ++i) {
    const uint8_t bit = static_cast<uint8_t>(1u << (pos % 8));
    d[pos / 8] =
        static_cast<uint8_t>(((v >> (len - 1 - i)) & 1) ? d[pos / 8] | bit : d[pos / 8] & ~bit);
    pos = pos % 8 == 0 ? pos + 15 : pos - 1;
  }
}

std::string map_error(const std::string& map_text, const dbc::Database& db) {
  try {
    parse_imu_map(map_text, "m.toml", db);
  } catch (const rig::InputError& e) {
    return e.what();
  }
  return "";
}

/// The emulator's stream: Quantizer + encode_sample (+ health), 2 kHz.
std::vector<CanFrame> emulator_stream(int samples, uint32_t t0_us) {
  std::vector<CanFrame> v;
  Quantizer q;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0, 1);
  for (int i = 0; i < samples; ++i) {
    const double th[3] = {1e-5 * n(rng), 2e-4 * std::sin(i * 1e-3), -3e-9 * i};
    const double dv[3] = {1e-3 * n(rng), 4.9e-3 + 1e-4 * n(rng), -2e-6 * i};
    WireSample s;
    q.quantize(th, dv, s);
    s.counter = static_cast<uint16_t>(65500 + i);  // wraps
    s.time_us = t0_us + 500u * static_cast<uint32_t>(i);
    s.status = static_cast<uint8_t>(i % 97 == 0 ? kClockUnsynced : 0);
    for (const auto& f : encode_sample(s)) v.push_back(f);
    if (i % 200 == 0)
      v.push_back(encode_health({s.counter, static_cast<int16_t>(2512 + i % 7), 2000, 0}));
  }
  return v;
}
}  // namespace

TEST(ImuDbc, OurLayoutThroughTheDbcPathEqualsTheBuiltInDecoderBitForBit) {
  // GIVEN proto/imu.dbc + proto/imu-map.toml and the emulator's frames
  // (the clock wraps at 2^32 us inside the stream), with faults injected:
  // a lost frame, a corrupted CRC, a wrong-DLC frame, a duplicate sample
  const auto db = dbc::read_dbc(RIG_SOURCE_DIR "/proto/imu.dbc");
  DbcStreamDecoder dbc_dec(load_imu_map(RIG_SOURCE_DIR "/proto/imu-map.toml", db));
  StreamDecoder built_in;
  auto frames = emulator_stream(20000, 0xFFFFFFFFu - 3'000'000u);
  frames.erase(frames.begin() + 4001);  // a lost frame
  frames[8003].data[7] ^= 1;            // a bad checksum
  frames[12000].len = 7;                // a wrong DLC
  size_t s0 = 16000;                    // a duplicate sample: frames base+0..3 again
  while (frames[s0].id != kDefaultBaseId) ++s0;
  const std::vector<CanFrame> dup(frames.begin() + static_cast<long>(s0),
                                  frames.begin() + static_cast<long>(s0) + 4);
  frames.insert(frames.begin() + static_cast<long>(s0) + 4, dup.begin(), dup.end());
  CanFrame foreign;
  foreign.id = 0x555;
  foreign.len = 2;
  frames.insert(frames.begin() + 100, foreign);
  // WHEN both decode them
  size_t compared = 0;
  for (const auto& f : frames) {
    Reading a, b;
    const FrameEvent ea = built_in.push(f, a);
    const FrameEvent eb = dbc_dec.push(f, b);
    // THEN every sample is the same to the last bit, and so is every counter
    ASSERT_EQ(ea == FrameEvent::sample, eb == FrameEvent::sample);
    if (ea != FrameEvent::sample) continue;
    ++compared;
    ASSERT_EQ(std::memcmp(&a.t_s, &b.t_s, sizeof a.t_s), 0) << a.t_s << " " << b.t_s;
    ASSERT_EQ(a.time_us, b.time_us);
    ASSERT_EQ(a.counter, b.counter);
    ASSERT_EQ(a.status, b.status);
    for (int i = 0; i < 3; ++i) {
      ASSERT_EQ(std::memcmp(&a.dtheta_rad[i], &b.dtheta_rad[i], 8), 0) << i;
      ASSERT_EQ(std::memcmp(&a.dv_mps[i], &b.dv_mps[i], 8), 0) << i;
    }
  }
  EXPECT_GT(compared, 19990u);
  const StreamCounters& x = built_in.counters();
  const StreamCounters& y = dbc_dec.counters();
  EXPECT_EQ(x.frames, y.frames);
  EXPECT_EQ(x.samples, y.samples);
  EXPECT_EQ(x.lost, y.lost);
  EXPECT_EQ(x.duplicates, y.duplicates);
  EXPECT_EQ(x.bad_checksum, y.bad_checksum);
  EXPECT_EQ(x.incomplete, y.incomplete);
  EXPECT_EQ(x.malformed, y.malformed);
  EXPECT_EQ(x.foreign, y.foreign);
  EXPECT_EQ(x.health, y.health);
  EXPECT_EQ(x.status_flagged, y.status_flagged);
  EXPECT_EQ(y.malformed, 1u);
  EXPECT_EQ(y.bad_checksum, 1u);
  EXPECT_EQ(y.duplicates, 1u);
  EXPECT_EQ(built_in.temperature_c(), dbc_dec.temperature_c());
}

TEST(ImuDbc, ForeignMotorolaRatesWithMultiplexedStatus) {
  const auto db = dbc::read_dbc(kData + "acme-motorola.dbc");
  DbcStreamDecoder dec(load_imu_map(kData + "acme-motorola-map.toml", db));
  constexpr double deg = std::numbers::pi / 180;
  // Hand-built frames: constant sensor rates (10, -20, 30.5) deg/s and
  // accelerations (0.1, -0.2, 1) g; page 0 carries status 3 (valid), page 1
  // temperature raw 30 (25 degC); on sample 5 the status says accel invalid.
  auto frames_of = [&](uint8_t seq, uint8_t page, uint8_t low6) {
    CanFrame g, a;
    g.id = 384, a.id = 385, g.len = a.len = 8;
    put_motorola(g.data.data(), 7, 16, static_cast<uint16_t>(1000));
    put_motorola(g.data.data(), 23, 16, static_cast<uint16_t>(-2000));
    put_motorola(g.data.data(), 39, 16, static_cast<uint16_t>(3050));
    put_motorola(g.data.data(), 55, 8, seq);
    put_motorola(a.data.data(), 7, 16, static_cast<uint16_t>(200));
    put_motorola(a.data.data(), 23, 16, static_cast<uint16_t>(-400));
    put_motorola(a.data.data(), 39, 16, static_cast<uint16_t>(2000));
    put_motorola(a.data.data(), 55, 8, seq);
    put_motorola(a.data.data(), 63, 2, page);
    put_motorola(a.data.data(), 61, 6, low6);
    return std::array<CanFrame, 2>{g, a};
  };
  std::vector<Reading> got;
  for (int i = 0; i < 12; ++i) {
    const uint8_t seq = static_cast<uint8_t>(250 + i);  // wraps at 256
    auto fr = frames_of(seq, i % 2 ? 1 : 0, i % 2 ? 30 : (i == 4 ? 1 : 3));
    if (i == 7) std::swap(fr[0], fr[1]);  // by counter: order does not matter
    for (const auto& f : fr) {
      Reading r;
      if (dec.push(f, r) == FrameEvent::sample) got.push_back(r);
    }
  }
  ASSERT_EQ(got.size(), 11u);  // the first sample starts the rate integration
  EXPECT_EQ(dec.counters().lost, 0u);
  EXPECT_EQ(dec.counters().incomplete, 0u);
  EXPECT_DOUBLE_EQ(dec.temperature_c(), 30 * 1.5 - 20);
  for (size_t i = 0; i < got.size(); ++i) {
    const Reading& r = got[i];
    EXPECT_NEAR(r.t_s, (i + 1) * 0.01, 1e-12);
    // body x = sensor y, body y = sensor x, body z = -sensor z; dt = 1/100 s
    EXPECT_NEAR(r.dtheta_rad[0], -20.0 * deg * 0.01, 1e-15);
    EXPECT_NEAR(r.dtheta_rad[1], 10.0 * deg * 0.01, 1e-15);
    EXPECT_NEAR(r.dtheta_rad[2], -30.5 * deg * 0.01, 1e-15);
    EXPECT_NEAR(r.dv_mps[0], -0.2 * kStandardGravityMps2 * 0.01, 1e-15);
    EXPECT_NEAR(r.dv_mps[1], 0.1 * kStandardGravityMps2 * 0.01, 1e-15);
    EXPECT_NEAR(r.dv_mps[2], -1.0 * kStandardGravityMps2 * 0.01, 1e-15);
    // status from sample 4 (page 0, accel bit clear) until the next page 0
    EXPECT_EQ(r.status != 0, i + 1 == 4 || i + 1 == 5) << i;
  }
  // A frame of the next sample replaces a partial one: counted, dropped.
  auto a = frames_of(10, 0, 3), b = frames_of(11, 0, 3);
  Reading r;
  dec.push(a[0], r);
  EXPECT_EQ(dec.push(b[1], r), FrameEvent::incomplete);
  // A wrong DLC: counted malformed, dropped, no crash.
  CanFrame shortf = b[0];
  shortf.len = 6;
  EXPECT_EQ(dec.push(shortf, r), FrameEvent::malformed);
  EXPECT_EQ(dec.counters().malformed, 1u);
}

TEST(ImuDbc, RateIntegrationTrapezoidErrorOnARamp) {
  // A rate ramp w(t) = a t sampled at its instants: the trapezoid rule
  // integrates it exactly; the rectangle rule is off by a t_s^2 / 2 per
  // sample. (For a sine of frequency f the trapezoid's relative error is
  // (2 pi f T)^2 / 12: 8e-3 at 10 Hz sampled at 200 Hz, 8e-5 at 1 Hz; the turntable's dwells
  // are constant rates, where both rules are exact.)
  const auto db = dbc::read_dbc(kData + "acme-motorola.dbc");
  std::string map_text;
  {
    std::ifstream in(kData + "acme-motorola-map.toml");
    map_text.assign(std::istreambuf_iterator<char>(in), {});
  }
  auto run = [&](const std::string& text) {
    DbcStreamDecoder dec(parse_imu_map(text, "m.toml", db));
    double sum = 0;
    for (int i = 0; i < 101; ++i) {
      CanFrame g, a;
      g.id = 384, a.id = 385, g.len = a.len = 8;
      put_motorola(g.data.data(), 7, 16, static_cast<uint16_t>(i * 10));  // rate_x = 0.1 i deg/s
      put_motorola(g.data.data(), 55, 8, static_cast<uint8_t>(i));
      put_motorola(a.data.data(), 55, 8, static_cast<uint8_t>(i));
      Reading r;
      dec.push(g, r);
      if (dec.push(a, r) == FrameEvent::sample) sum += r.dtheta_rad[1];
    }
    return sum;
  };
  constexpr double deg = std::numbers::pi / 180;
  const double exact = 0.5 * (0.1 / 0.01) * deg * 1.0 * 1.0;  // integral of 10 t deg/s over 1 s
  EXPECT_NEAR(run(map_text), exact, 1e-15);
  std::string rect = map_text;
  rect.replace(rect.find("\"trapezoid\""), 11, "\"rectangle\"");
  EXPECT_NEAR(run(rect) - exact, 0.5 * 10 * deg * 0.01 * 1.0, 1e-12);  // a T/2 lag
}

TEST(ImuDbc, ForeignFdFloat32TwoSamplesPerFrame) {
  const auto db = dbc::read_dbc(kData + "ximu-fd.dbc");
  DbcStreamDecoder dec(load_imu_map(kData + "ximu-fd-map.toml", db));
  std::vector<Reading> got;
  for (uint16_t fc = 0; fc < 5; ++fc) {
    uint8_t d[64] = {};
    for (int k = 0; k < 2; ++k)
      for (int q = 0; q < 6; ++q) {
        const float v = static_cast<float>((q < 3 ? 1e-6 : 1e-3) * (q + 1) * (2 * fc + k + 1));
        std::memcpy(d + 24 * k + 4 * q, &v, 4);
      }
    const uint32_t t_us = 1000u + 1000u * fc;  // end of sample 1
    std::memcpy(d + 48, &t_us, 4);
    std::memcpy(d + 52, &fc, 2);
    d[54] = fc == 3 ? 0x40 : 0;
    const int16_t temp = 4321;
    std::memcpy(d + 55, &temp, 2);
    Reading r;
    if (dec.push(0x18FFF000u + (2566918144u - 0x80000000u - 0x18FFF000u), true, false, d, 64, r) ==
        FrameEvent::sample) {
      got.push_back(r);
      while (dec.pop(r)) got.push_back(r);
    }
  }
  ASSERT_EQ(got.size(), 10u);
  EXPECT_EQ(dec.counters().lost, 0u);
  EXPECT_DOUBLE_EQ(dec.temperature_c(), 43.21);
  for (size_t j = 0; j < got.size(); ++j) {
    EXPECT_EQ(got[j].counter, j);
    EXPECT_NEAR(got[j].t_s, 0.0005 + 0.0005 * j, 1e-12);
    for (int q = 0; q < 3; ++q) {
      EXPECT_EQ(got[j].dtheta_rad[q], static_cast<float>(1e-6 * (q + 1) * (j + 1)));
      EXPECT_EQ(got[j].dv_mps[q], static_cast<float>(1e-3 * (q + 4) * (j + 1)));
    }
    EXPECT_EQ(got[j].status, j / 2 == 3 ? 0x40 : 0);
  }
  // 8 bytes where 64 are due: dropped, counted.
  Reading r;
  uint8_t d[64] = {};
  EXPECT_EQ(dec.push(2566918144u - 0x80000000u, true, false, d, 8, r), FrameEvent::malformed);
  EXPECT_EQ(dec.push(2566918144u - 0x80000000u, false, false, d, 64, r), FrameEvent::foreign);
}

TEST(ImuDbc, BadMapsNameTheMapLineAndTheSignal) {
  const auto ours = dbc::read_dbc(RIG_SOURCE_DIR "/proto/imu.dbc");
  const auto acme = dbc::read_dbc(kData + "acme-motorola.dbc");
  std::string base;
  {
    std::ifstream in(RIG_SOURCE_DIR "/proto/imu-map.toml");
    base.assign(std::istreambuf_iterator<char>(in), {});
  }
  auto with = [&](std::string from, std::string to) {
    std::string t = base;
    const auto p = t.find(from);
    EXPECT_NE(p, std::string::npos) << from;
    return t.replace(p, from.size(), to);
  };
  // A signal the DBC lacks.
  std::string e = map_error(with("IMU_DTHETA_XY.dtheta_y", "IMU_DTHETA_XY.dtheta_q"), ours);
  EXPECT_NE(e.find("m.toml:14: gyro.y names signal dtheta_q, which message IMU_DTHETA_XY"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("use one of: dtheta_x, dtheta_y"), std::string::npos) << e;
  // A message the DBC lacks.
  e = map_error(with("\"IMU_DV_YZ\",", "\"IMU_DV_Q\","), ours);
  EXPECT_NE(e.find("m.toml:8: messages entry \"IMU_DV_Q\" is not a message of"), std::string::npos)
      << e;
  // A signal too narrow for the range asked: 16 bits at 0.01 deg/s reach 327.67 deg/s.
  std::string acme_map;
  {
    std::ifstream in(kData + "acme-motorola-map.toml");
    acme_map.assign(std::istreambuf_iterator<char>(in), {});
  }
  std::string narrow = acme_map;
  narrow.replace(narrow.find("range = 300"), 11, "range = 400");
  e = map_error(narrow, acme);
  EXPECT_NE(e.find("m.toml:14: gyro.x = ACME_GYRO.rate_y reaches only +-327.67 deg/s (16 bits at "
                   "factor 0.01) but range = 400 deg/s"),
            std::string::npos)
      << e;
  // A unit that is not one of the list.
  e = map_error(with("[gyro]\n", "[gyro]\nunit = \"furlong\"\n"), ours);
  EXPECT_NE(e.find("gyro.x unit \"furlong\" (the map's) is not one of rad, mrad"),
            std::string::npos)
      << e;
  // A DBC unit of the wrong kind: increments mapped as rates.
  e = map_error(with("quantity = \"increments\"", "quantity = \"rates\""), ours);
  EXPECT_NE(e.find("gyro.x signal dtheta_x's unit \"rad\""), std::string::npos) << e;
  // Unknown key, multiplexed axis.
  e = map_error(with("[gyro]\n", "[gyro]\nscale = 2\n"), ours);
  EXPECT_NE(e.find("m.toml:13: gyro.scale is not a known key of [gyro]"), std::string::npos) << e;
  std::string muxed = acme_map;
  muxed.replace(muxed.find("\"ACME_ACCEL.seq\"]"), 17, "\"ACME_ACCEL.seq\"]\n");
  muxed.replace(muxed.find("y = \"ACME_GYRO.rate_x\""), 22, "y = \"ACME_ACCEL.status\"");
  e = map_error(muxed, acme);
  EXPECT_NE(e.find("gyro.y names status, a multiplexed signal"), std::string::npos) << e;
}
