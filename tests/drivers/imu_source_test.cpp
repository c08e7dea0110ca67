#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "../loopback_port.h"
#include "rig/drivers/imu_source.h"
#include "rig/proto/candump.h"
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

namespace {
/// Collects a capture as rigd's ImuStream writes it to bus.log.
struct CaptureTap final : FrameTap {
  std::vector<std::pair<uint64_t, CanFrame>> frames;
  std::optional<uint64_t> tick_offset;
  void on_frame(uint64_t t_us, const CanFrame& f) noexcept override { frames.push_back({t_us, f}); }
  void on_capture_start(uint64_t off) noexcept override { tick_offset = off; }
};

/// Streams `frames` through `src` in chunks (the capture switched on after
/// `capture_at` frames, off after `capture_end`); returns every reading.
std::vector<ImuReading> stream_with_capture(CanTransport& tx, CanImuSource& src,
                                            const std::vector<CanFrame>& frames, size_t capture_at,
                                            size_t capture_end, CaptureTap& tap) {
  std::vector<ImuReading> got, buf(97);  // an odd batch: reads end inside messages
  auto send_and_read = [&](size_t from, size_t to) {
    for (size_t i = from; i < to; i += 50)
      tx.send(std::span<const CanFrame>(frames.data() + i, std::min<size_t>(50, to - i)));
    for (int idle = 0; idle < 3;) {
      const size_t n = src.read(buf, std::chrono::milliseconds(20));
      got.insert(got.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
      idle = n == 0 ? idle + 1 : 0;
    }
  };
  send_and_read(0, capture_at);
  src.set_capture(&tap);
  send_and_read(capture_at, capture_end);
  src.set_capture(nullptr);
  send_and_read(capture_end, frames.size());
  return got;
}

/// What a decoder started on the capture gives (rigcal solve --from-candump).
std::vector<imu::Reading> replay(const imu::ImuDecoder& like, const CaptureTap& tap) {
  imu::ImuDecoder dec = like.fresh();
  dec.set_tick_offset(tap.tick_offset.value_or(0));
  std::vector<imu::Reading> out;
  imu::Reading r;
  for (const auto& [t, f] : tap.frames) {
    if (dec.push(f, r) != imu::FrameEvent::sample) continue;
    out.push_back(r);
    while (dec.pop(r)) out.push_back(r);
  }
  return out;
}

void expect_capture_reproduces(const std::vector<ImuReading>& live,
                               const std::vector<imu::Reading>& replayed, size_t min_samples) {
  std::vector<const ImuReading*> captured;
  for (const auto& r : live)
    if (r.captured) captured.push_back(&r);
  ASSERT_GE(captured.size(), min_samples);
  ASSERT_EQ(replayed.size(), captured.size());
  for (size_t i = 0; i < captured.size(); ++i) {
    const ImuReading& a = *captured[i];
    const imu::Reading& b = replayed[i];
    // Bit for bit: what imu.csv holds is what the replay gives.
    ASSERT_EQ(a.sample.t_s, b.t_s) << i;
    for (int k = 0; k < 3; ++k) {
      ASSERT_EQ(a.sample.dtheta_b[k], b.dtheta_rad[static_cast<size_t>(k)]) << i;
      ASSERT_EQ(a.sample.dv_b[k], b.dv_mps[static_cast<size_t>(k)]) << i;
    }
  }
}
}  // namespace

TEST(CanImuSource, CaptureReplaysToTheCapturedSamplesBitForBit) {
  // GIVEN our own layout whose 32-bit IMU clock wrapped before the capture
  // starts (the live decoder has unwrapped it once, a fresh one has not)
  std::vector<CanFrame> frames;
  imu::Quantizer q;
  const uint32_t t0_us = 0xFFFFFFFFu - 300000u;  // wraps after 600 samples at 2 kHz
  for (int i = 0; i < 3000; ++i) {
    const double th[3] = {1e-6 * std::sin(i * 0.01), 2e-6, -3e-9 * i};
    const double dv[3] = {1e-4, 4.9e-3 + 1e-6 * std::cos(i * 0.1), -2e-6};
    imu::WireSample s;
    q.quantize(th, dv, s);
    s.counter = static_cast<uint16_t>(i);
    s.time_us = t0_us + 500u * static_cast<uint32_t>(i);
    for (const auto& f : imu::encode_sample(s)) frames.push_back(f);
    if (i % 200 == 0) frames.push_back(imu::encode_health({s.counter, 2500, 2000, 0}));
  }
  auto bus = VirtualCanBus::get("imu-capture");
  auto tx = bus->open();
  CanImuSource src(bus->open(1 << 20));
  CaptureTap tap;
  // WHEN the capture starts inside a sample (frame 2 of sample 1001) and ends inside one
  const auto live = stream_with_capture(*tx, src, frames, 4 * 1001 + 6 + 2, 4 * 2500 + 13 + 1, tap);
  // THEN it starts at the next sample boundary, with the wrap in its tick offset,
  ASSERT_TRUE(tap.tick_offset.has_value());
  EXPECT_EQ(*tap.tick_offset, uint64_t{1} << 32);
  EXPECT_EQ(tap.frames.front().second.id, imu::kDefaultBaseId);
  // and a fresh decoder on the captured frames gives exactly the samples flagged captured
  expect_capture_reproduces(live, replay(imu::ImuDecoder(), tap), 1400);
  // frames are stamped with the sensor time of the newest sample (us)
  EXPECT_EQ(tap.frames[3].first, static_cast<uint64_t>(std::llround(live.back().sample.t_s * 1e6)) -
                                     500u * (2999 - 1002));
}

TEST(CanImuSource, CaptureOfRatesThroughAnImuMapReplaysBitForBit) {
  // GIVEN the ACME layout (Motorola 16-bit rates, integrated here; a
  // multiplexed status; two messages tied by an 8-bit counter; no time stamp)
  const std::string data = RIG_TEST_DATA_DIR "/dbc/";
  const imu::ImuDecoder dec =
      imu::load_imu_decoder({data + "acme-motorola.dbc", data + "acme-motorola-map.toml"});
  const imu::DbcImuLayout& l = *dec.layout();
  std::vector<CanFrame> frames;
  for (int i = 0; i < 2000; ++i) {
    CanFrame g, a;
    g.id = l.messages[0].id, a.id = l.messages[1].id, g.len = a.len = 8;
    for (size_t k = 0; k < 3; ++k) {
      const imu::MappedSignal& gs = l.gyro[0][k];
      const imu::MappedSignal& as = l.accel[0][k];
      gs.sig.field.insert((gs.slot == 0 ? g : a).data.data(),
                          static_cast<uint64_t>(static_cast<int64_t>(1000 * k + (i * 7) % 300)));
      as.sig.field.insert((as.slot == 0 ? g : a).data.data(),
                          static_cast<uint64_t>(static_cast<int64_t>(-500 + (i * 13) % 900)));
    }
    l.message_counter[0].sig.field.insert(g.data.data(), static_cast<uint64_t>(i));
    l.message_counter[1].sig.field.insert(a.data.data(), static_cast<uint64_t>(i));
    l.status.sig.field.insert(a.data.data(), 3);  // page 0 (valid)
    frames.push_back(g);
    frames.push_back(a);
  }
  auto bus = VirtualCanBus::get("imu-capture-dbc");
  auto tx = bus->open();
  CanImuSource src(bus->open(1 << 20), dec);
  CaptureTap tap;
  // WHEN the capture starts after 300 samples (the counter has wrapped) inside a sample
  const auto live = stream_with_capture(*tx, src, frames, 2 * 300 + 1, 2 * 1700, tap);
  // THEN the first captured sample only starts a replay's integration (not
  // flagged captured), the time comes from the counter at rate_hz, and
  // the replay is the flagged samples bit for bit
  ASSERT_TRUE(tap.tick_offset.has_value());
  EXPECT_EQ(*tap.tick_offset, 301u);
  expect_capture_reproduces(live, replay(dec, tap), 1300);
}

namespace {
/// Runs `argv` as a child process with its output in `out`; returns its pid.
pid_t spawn(const std::vector<std::string>& argv, const std::string& out) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 1);
    dup2(fd, 2);
    std::vector<char*> a;
    for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
    a.push_back(nullptr);
    execv(a[0], a.data());
    _exit(127);
  }
  return pid;
}
int wait_exit(pid_t pid, std::chrono::seconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  int st = 0;
  while (waitpid(pid, &st, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > end) {
      kill(pid, SIGKILL);
      waitpid(pid, &st, 0);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}
std::string slurp(const std::string& f) {
  std::ifstream in(f);
  return {std::istreambuf_iterator<char>(in), {}};
}
}  // namespace

TEST(RigsimReplay, PlaysACaptureOntoSocketcandFrameForFrame) {
  // GIVEN a capture of 2000 samples of our layout (candump -L lines) with a
  //       64-byte CAN FD frame every 100 samples (ID##1...: main refused them)
  const auto dir =
      std::filesystem::temp_directory_path() / ("rigsim-replay-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string log = (dir / "bus.log").string();
  std::vector<CanFrame> frames;
  {
    std::string text;
    for (uint16_t i = 1; i <= 2000; ++i)
      for (const auto& f : sample_frames(i)) {
        rig::proto::candump::append_line(text, 500u * i, "can0", f);
        frames.push_back(f);
        if (i % 100 == 0 && f.id == 0x103) {
          CanFrame fd;
          fd.id = 0x110, fd.flags = CanFrame::kFd | CanFrame::kBrs, fd.len = 64;
          for (size_t b = 0; b < 64; ++b) fd.data[b] = static_cast<uint8_t>(i + b);
          rig::proto::candump::append_line(text, 500u * i, "can0", fd);
          frames.push_back(fd);
        }
      }
    std::ofstream(log) << text;
  }
  const int port = rig::test_support::free_port();
  ASSERT_GT(port, 0);
  const std::string spec = "socketcand:127.0.0.1:" + std::to_string(port) + ":can0";
  // WHEN rigsim replay plays it at time scale 10 (0.1 s of wall time per sensor second)
  const pid_t pid =
      spawn({RIG_BIN_DIR "/rigsim", "replay", log, "--imu", spec, "--time-scale", "10"},
            (dir / "replay.out").string());
  std::unique_ptr<CanTransport> t;
  for (int i = 0; i < 300 && !t; ++i) {
    try {
      t = open_can(spec);
    } catch (const std::exception&) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  ASSERT_TRUE(t) << slurp((dir / "replay.out").string());
  std::vector<CanFrame> got, buf(256);
  while (got.size() < frames.size()) {
    const size_t n = t->receive(buf, std::chrono::milliseconds(2000));
    if (n == 0) break;
    got.insert(got.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
  }
  // THEN every frame arrives once, in order, and it exits 0 within about 0.1 s of wall time
  EXPECT_EQ(wait_exit(pid, std::chrono::seconds(20)), 0) << slurp((dir / "replay.out").string());
  ASSERT_EQ(got.size(), frames.size());
  EXPECT_TRUE(got == frames);
  // A capture with a garbage line: file:line, exit 2, nothing played.
  { std::ofstream(log) << "(0.000500) can0 100#0102\nnot a frame\n"; }
  const pid_t bad =
      spawn({RIG_BIN_DIR "/rigsim", "replay", log, "--imu", spec}, (dir / "bad.out").string());
  EXPECT_EQ(wait_exit(bad, std::chrono::seconds(20)), 2);
  const std::string err = slurp((dir / "bad.out").string());
  EXPECT_NE(err.find(log + ":2: "), std::string::npos) << err;
  std::filesystem::remove_all(dir);
}

// GIVEN a CAN link that reports a condition that can lose frames
// THEN the IMU source hands its warning on (rigd logs it at start)
TEST(CanImuSource, HandsOnItsLinksWarning) {
  struct WarningLink final : CanTransport {
    void send(std::span<const CanFrame>) override {}
    size_t receive(std::span<CanFrame>, std::chrono::milliseconds) override { return 0; }
    std::string describe() const override { return "test-link"; }
    std::string link_warning() const override { return "test-link: buffer capped"; }
  };
  CanImuSource src(std::make_unique<WarningLink>(), imu::ImuDecoder());
  EXPECT_EQ(src.link_warning(), "test-link: buffer capped");
  CanImuSource quiet(VirtualCanBus::get("imu-link-warning")->open(), imu::ImuDecoder());
  EXPECT_EQ(quiet.link_warning(), "");
}
