#include <gtest/gtest.h>

#include <vector>

#include "rig/drivers/imu_source.h"
#include "rig/sim/serve/imu_publisher.h"

using namespace rig::drivers;
namespace imu = rig::proto::imu;

namespace {
std::vector<CanFrame> sample_frames(uint16_t counter) {
  imu::WireSample s;
  s.dtheta = {100, 200, 300};
  s.dv = {1, 2, 3};
  s.counter = counter;
  s.time_us = 500u * counter;
  auto f = imu::encode_sample(s);
  return {f.begin(), f.end()};
}
size_t drain(ImuSource& src, std::vector<ImuReading>& got, size_t want) {
  std::vector<ImuReading> buf(512);
  for (int i = 0; i < 200 && got.size() < want; ++i) {
    const size_t n = src.read(buf, std::chrono::milliseconds(20));
    got.insert(got.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
  }
  return got.size();
}
}  // namespace

TEST(CanImuSource, PublisherToSourceOverTheVirtualBusIsLossless) {
  // GIVEN a 2 kHz publisher on an in-process bus, unpaced
  auto bus = VirtualCanBus::get("imu-lossless");
  auto tx = bus->open();
  CanImuSource src(bus->open(1 << 20));
  rig::sim::serve::PublisherOptions po;
  po.rate_hz = 2000;
  po.time_scale = 0;
  po.max_samples = 20000;
  const double w = 1e-3;
  rig::sim::serve::ImuPublisher pub(
      *tx,
      [&](double t) {
        rig::sim::serve::ImuIncrement inc;
        inc.t_s = t;
        inc.dtheta_rad = {w / 2000, 0, 0};
        inc.dv_mps = {0, 0, 9.80665 / 2000};
        return inc;
      },
      po);
  pub.start();
  // WHEN 10 s of samples are read
  std::vector<ImuReading> got;
  drain(src, got, 20000);
  pub.stop();
  // THEN every sample arrives once, in order, with the IMU clock and the right sums
  ASSERT_EQ(got.size(), 20000u);
  const auto c = src.counters();
  EXPECT_EQ(c.lost, 0u);
  EXPECT_EQ(c.bad_checksum, 0u);
  EXPECT_EQ(c.health, 100u);  // 10 Hz health frames over 10 s
  double sum = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    sum += got[i].sample.dtheta_b.x();
    if (i) {
      EXPECT_NEAR(got[i].sample.t_s - got[i - 1].sample.t_s, 5e-4, 1.1e-6);
    }
  }
  EXPECT_NEAR(sum, w * 10.0, imu::kDthetaLsbRad);
  EXPECT_NEAR(src.temperature_c(), 25.0, 0.01);
}

TEST(CanImuSource, LossDuplicateReorderAndBadChecksumAreCounted) {
  auto bus = VirtualCanBus::get("imu-faults");
  auto tx = bus->open();
  CanImuSource src(bus->open());
  std::vector<CanFrame> frames;
  auto add = [&](std::vector<CanFrame> f) { frames.insert(frames.end(), f.begin(), f.end()); };
  add(sample_frames(1));
  add(sample_frames(2));
  add(sample_frames(2));  // duplicate
  add(sample_frames(5));  // 3, 4 lost...
  add(sample_frames(4));  // ...4 arrives late
  auto bad = sample_frames(6);
  bad[0].data[0] ^= 0x01;  // bad checksum
  add(bad);
  add(sample_frames(7));
  tx->send(frames);
  std::vector<ImuReading> got;
  drain(src, got, 4);
  ASSERT_EQ(got.size(), 4u);
  EXPECT_EQ(got[3].counter, 7);
  const auto c = src.counters();
  EXPECT_EQ(c.duplicates, 1u);
  EXPECT_EQ(c.reordered, 1u);
  EXPECT_EQ(c.bad_checksum, 1u);
  EXPECT_EQ(c.lost, 2u);  // 3 and 6
}
