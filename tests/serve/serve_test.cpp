// `rigsim serve` end to end: the emulator runs as a subprocess on loopback
// (free ports, time scale 50-100) and the project's own clients talk to it
// the way the daemon does: ModbusTurntable for the table, the socketcand
// CanImuSource for the IMU.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <future>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "../loopback_port.h"
#include "rig/base/units.h"
#include "rig/drivers/error.h"
#include "rig/drivers/imu_source.h"
#include "rig/drivers/modbus_turntable.h"
#include "rig/drivers/turntable.h"
#include "rig/proto/run_format.h"
#include "rig/sim/record.h"
#include "rig/sim/scenario.h"

extern char** environ;

using namespace rig::drivers;
using namespace std::chrono_literals;
using rig::kArcsec;
using rig::kDeg;
using Clock = std::chrono::steady_clock;

namespace {

using rig::test_support::free_port;

const std::string kRigsim = std::string(RIG_BIN_DIR) + "/rigsim";
const std::string kIdeal = std::string(RIG_SERVE_TEST_DIR) + "/ideal.toml";

bool wait_for(const std::function<bool()>& cond, std::chrono::milliseconds timeout) {
  const auto end = Clock::now() + timeout;
  while (Clock::now() < end) {
    if (cond()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return cond();
}

/// Runs a driver command and waits for its completion text ("" = ok).
template <class F>
std::string run(F&& f) {
  auto p = std::make_shared<std::promise<std::string>>();
  auto fut = p->get_future();
  f([p](const std::string& e) { p->set_value(e); });
  if (fut.wait_for(5s) != std::future_status::ready) return "completion never came";
  return fut.get();
}

/// `rigsim serve` as a child process; SIGKILLed if the test leaves early.
class Served {
 public:
  Served(double time_scale, std::vector<std::string> extra) {
    mb_port_ = free_port();
    do can_port_ = free_port();
    while (can_port_ == mb_port_);
    std::vector<std::string> args = {
        kRigsim, "serve",    "--turntable",  turntable_spec(),
        "--imu", imu_spec(), "--time-scale", std::to_string(time_scale)};
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (auto& s : args) argv.push_back(s.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, kRigsim.c_str(), nullptr, nullptr, argv.data(), environ) != 0) pid_ = -1;
  }
  ~Served() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  bool started() const { return pid_ > 0; }
  std::string turntable_spec() const { return "modbus-tcp:127.0.0.1:" + std::to_string(mb_port_); }
  std::string imu_spec() const {
    return "socketcand:127.0.0.1:" + std::to_string(can_port_) + ":can0";
  }

  /// The IMU stream, retried while the server comes up.
  std::unique_ptr<ImuSource> imu() const {
    for (int i = 0;; ++i) {
      try {
        return open_imu_source(imu_spec());
      } catch (const DriverError&) {
        if (i >= 100) throw;
        std::this_thread::sleep_for(50ms);
      }
    }
  }
  /// A connected turntable client, retried while the server comes up.
  std::unique_ptr<ModbusTurntable> turntable(ModbusOptions o = {}) const {
    for (int i = 0;; ++i) {
      auto tt = std::make_unique<ModbusTurntable>(parse_turntable_spec(turntable_spec()), o);
      try {
        tt->connect();
        return tt;
      } catch (const DriverError&) {
        if (i >= 20) throw;
        std::this_thread::sleep_for(50ms);
      }
    }
  }

  /// SIGTERM, then the exit status (-1: did not exit within 10 s or not normally).
  int terminate() {
    if (pid_ <= 0) return -1;
    ::kill(pid_, SIGTERM);
    const auto end = Clock::now() + 10s;
    int st = 0;
    while (Clock::now() < end) {
      const pid_t r = ::waitpid(pid_, &st, WNOHANG);
      if (r == pid_) {
        pid_ = -1;
        return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
      }
      std::this_thread::sleep_for(10ms);
    }
    return -1;
  }

 private:
  pid_t pid_ = -1;
  int mb_port_ = 0, can_port_ = 0;
};

/// Reads the IMU stream on a thread into a vector.
class Collector {
 public:
  explicit Collector(ImuSource& src) : src_(src), thread_([this] { loop(); }) {}
  ~Collector() { stop(); }
  void stop() {
    stopping_ = true;
    if (thread_.joinable()) thread_.join();
  }
  /// IMU time of the latest sample (s), -1 before any.
  double last_t() const { return last_t_.load(); }
  std::vector<ImuReading> take() {
    stop();
    return std::move(got_);
  }
  std::string error() {
    std::lock_guard lk(m_);
    return error_;
  }
  size_t size() const { return n_.load(); }
  /// Copy of the samples so far.
  std::vector<ImuReading> snapshot() {
    std::lock_guard lk(m_);
    return got_;
  }

 private:
  void loop() {
    std::vector<ImuReading> buf(512);
    try {
      while (!stopping_) {
        const size_t n = src_.read(buf, 20ms);
        if (n == 0) continue;
        std::lock_guard lk(m_);
        got_.insert(got_.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
        n_ = got_.size();
        last_t_ = got_.back().sample.t_s;
      }
    } catch (const std::exception& e) {
      std::lock_guard lk(m_);
      error_ = e.what();
    }
  }
  ImuSource& src_;
  std::mutex m_;
  std::vector<ImuReading> got_;
  std::string error_;
  std::atomic<bool> stopping_{false};
  std::atomic<double> last_t_{-1};
  std::atomic<size_t> n_{0};
  std::thread thread_;
};

/// Checks the stream is one unbroken run of samples 1/rate apart.
void expect_unbroken(const std::vector<ImuReading>& got, double rate_hz) {
  size_t gaps = 0, bad_dt = 0;
  for (size_t i = 1; i < got.size(); ++i) {
    if (static_cast<uint16_t>(got[i].counter - got[i - 1].counter) != 1) ++gaps;
    if (std::fabs(got[i].sample.t_s - got[i - 1].sample.t_s - 1.0 / rate_hz) > 1.5e-6) ++bad_dt;
  }
  EXPECT_EQ(gaps, 0u);
  EXPECT_EQ(bad_dt, 0u);
}

}  // namespace

TEST(RigsimServe, OuterAxis90DegOverTheWiresMatchesTheImuIncrements) {
  // GIVEN `rigsim serve` on an ideal rig (no table stop error, no IMU errors
  // or noise) at time scale 100
  const rig::sim::Scenario sc = rig::sim::load_scenario(kIdeal);
  Served srv(100, {"--scenario", kIdeal, "--seed", "3"});
  ASSERT_TRUE(srv.started());
  auto src = srv.imu();
  Collector imu(*src);
  auto tt = srv.turntable();
  EXPECT_NE(tt->identification().find("protocol 1.0"), std::string::npos);
  ASSERT_TRUE(wait_for([&] { return imu.size() > 20; }, 5s)) << imu.error();
  // The table starts at zero, at rest, every axis off.
  ASSERT_TRUE(wait_for([&] { return tt->state().polls > 0; }, 2s));
  for (Axis a : kAxes) {
    EXPECT_EQ(tt->state()[a].angle_rad, 0.0);
    EXPECT_EQ(tt->state()[a].mode, AxisMode::off);
  }

  // WHEN the outer axis is commanded to +90 deg at 1 deg/s
  EXPECT_EQ(run([&](Completion c) { tt->command_position(Axis::outer, 90 * kDeg, 1 * kDeg, c); }),
            "");
  // THEN it reports in_position at 90 deg (90 s of move: ~1 s of wall)
  ASSERT_TRUE(wait_for([&] { return tt->state()[Axis::outer].in_position; }, 20s));
  const TurntableState st = tt->state();
  EXPECT_NEAR(st[Axis::outer].angle_rad, 90 * kDeg, 0.1 * kArcsec);
  EXPECT_FALSE(st[Axis::outer].moving);
  EXPECT_GT(st.table_time_s, 90.0);
  // AND the IMU, read on past the table's clock, sums to the rotation.
  ASSERT_TRUE(wait_for([&] { return imu.last_t() > st.table_time_s + 1.0; }, 10s));
  const std::vector<ImuReading> got = imu.take();
  EXPECT_EQ(imu.error(), "");
  const auto c = src->counters();
  EXPECT_EQ(c.lost, 0u);
  EXPECT_EQ(c.bad_checksum, 0u);
  EXPECT_LE(c.incomplete, 1u);  // joining mid-sample may drop the first partial one
  EXPECT_EQ(c.reordered + c.duplicates, 0u);
  ASSERT_GT(got.size(), static_cast<size_t>(90 * sc.imu_rate_hz));
  expect_unbroken(got, sc.imu_rate_hz);

  // Expected: about body x (the outer axis at zero middle/inner) exactly
  // pi/2 -- the Earth rate has no East component; about y, z the Earth rate
  // [0, W cos(lat), W sin(lat)] (ENU) seen through Rx(theta)^T, integrated
  // by the trapezoid rule on the angle the x increments trace (its error is
  // below 1e-12 rad here); dv the same for gravity.
  const rig::Site site = sc.resolved_site();
  const double wn = site.earth_rate_radps * std::cos(site.latitude_rad);
  const double wu = site.earth_rate_radps * std::sin(site.latitude_rad);
  const double g = site.gravity_mps2;
  const double dt = 1.0 / sc.imu_rate_hz;
  double sum[3] = {0, 0, 0}, sum_dv[3] = {0, 0, 0}, want[3] = {0, 0, 0}, want_dv[3] = {0, 0, 0};
  double theta = 0;  // at rest at zero before the command
  for (const ImuReading& r : got) {
    for (int i = 0; i < 3; ++i) {
      sum[i] += r.sample.dtheta_b[i];
      sum_dv[i] += r.sample.dv_b[i];
    }
    const double th1 = theta + r.sample.dtheta_b[0];
    const double c0 = std::cos(theta), s0 = std::sin(theta), c1 = std::cos(th1), s1 = std::sin(th1);
    want[1] += 0.5 * dt * ((c0 * wn + s0 * wu) + (c1 * wn + s1 * wu));
    want[2] += 0.5 * dt * ((-s0 * wn + c0 * wu) + (-s1 * wn + c1 * wu));
    want_dv[1] += 0.5 * dt * g * (s0 + s1);
    want_dv[2] += 0.5 * dt * g * (c0 + c1);
    theta = th1;
  }
  want[0] = 90 * kDeg;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(sum[i], want[i], 1e-6) << "dtheta axis " << i;
  // The Earth rate is in: about y, z it is ~6e-3 rad over the run.
  EXPECT_GT(std::hypot(sum[1], sum[2]), 1e-3);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(sum_dv[i], want_dv[i], 1e-5) << "dv axis " << i;

  // AND SIGTERM is a clean exit 0.
  tt.reset();
  src.reset();
  EXPECT_EQ(srv.terminate(), 0);
}

TEST(RigsimServe, ALapsedWatchdogStopsTheAxes) {
  // GIVEN the paper rig at time scale 50 (writing the truth), a master with
  // a 200 ms watchdog turning the outer axis at 10 deg/s and the middle one
  // to 720 deg
  const rig::sim::Scenario paper = rig::sim::load_scenario("paper");
  const double rate_hz = paper.imu_rate_hz;
  const auto truth =
      std::filesystem::temp_directory_path() / ("rig-serve-truth-" + std::to_string(getpid()));
  Served srv(50, {"--scenario", "paper", "--seed", "1", "--truth-out", truth.string()});
  ASSERT_TRUE(srv.started());
  auto src = srv.imu();
  Collector imu(*src);
  {
    ModbusOptions o;
    o.watchdog_timeout = 200ms;
    auto tt = srv.turntable(o);
    EXPECT_EQ(run([&](Completion c) { tt->command_rate(Axis::outer, 10 * kDeg, c); }), "");
    EXPECT_EQ(
        run([&](Completion c) { tt->command_position(Axis::middle, 720 * kDeg, 10 * kDeg, c); }),
        "");
    ASSERT_TRUE(wait_for([&] { return tt->state()[Axis::outer].at_rate; }, 5s));
    std::this_thread::sleep_for(300ms);  // refreshed all along: still turning
    EXPECT_EQ(tt->state()[Axis::outer].mode, AxisMode::rate);
    EXPECT_FALSE(tt->state().watchdog_lapsed);
  }  // WHEN the master goes away and nobody refreshes the watchdog
  // THEN the table stops every axis, latches the lapse and fault code 3 (an
  // observer connects after the lapse: its own writes would refresh it)
  std::this_thread::sleep_for(500ms);
  auto obs = srv.turntable();
  ASSERT_TRUE(wait_for(
      [&] {
        const auto s = obs->state();
        return s.watchdog_lapsed && !s[Axis::outer].moving && !s[Axis::middle].moving;
      },
      5s));
  const TurntableState s = obs->state();
  for (Axis a : kAxes) {
    EXPECT_EQ(s[a].mode, AxisMode::off) << axis_name(a);
    EXPECT_TRUE(s[a].fault) << axis_name(a);
    EXPECT_EQ(s[a].fault_code, 3) << axis_name(a);  // watchdog lapsed
  }
  EXPECT_LT(s[Axis::middle].angle_rad, 700 * kDeg);  // stopped short of the target
  // AND the IMU sees the table at rest: |w_x| back to the Earth rate's size.
  // The IMU stream may lag the table's clock (slow builds): wait for samples
  // from a second after the table was seen at rest, on the shared sim clock.
  const double t_rest = std::max(imu.last_t(), s.table_time_s);
  ASSERT_TRUE(wait_for([&] { return imu.last_t() > t_rest + 1.0; }, 30s));
  const auto got = imu.take();
  ASSERT_GT(got.size(), 400u);
  double peak = 0;
  for (const auto& r : got) peak = std::max(peak, std::fabs(r.sample.dtheta_b[0]) * rate_hz);
  EXPECT_GT(peak, 9 * kDeg);  // it was turning at 10 deg/s
  const auto& last = got.back().sample;
  // at rest: what is left is the Earth rate (15 deg/h, shared among the
  // body axes by the stopped middle axis' angle), errors and noise
  EXPECT_LT(std::fabs(last.dtheta_b[0]) * rate_hz, 20 * rig::kDegPerHour);
  EXPECT_EQ(src->counters().lost, 0u);
  // AND motion is refused until the faults are cleared.
  EXPECT_NE(run([&](Completion c) {
              obs->command_rate(Axis::outer, 1 * kDeg, c);
            }).find("motion refused"),
            std::string::npos);
  EXPECT_EQ(run([&](Completion c) { obs->clear_faults(c); }), "");
  EXPECT_EQ(run([&](Completion c) { obs->command_rate(Axis::outer, 1 * kDeg, c); }), "");
  obs.reset();
  src.reset();
  EXPECT_EQ(srv.terminate(), 0);
  // AND the truth is the scenario's 21 errors (rig-calibration/1).
  const rig::Calibration cal = rig::read_calibration(truth);
  EXPECT_EQ(cal.method, "truth");
  EXPECT_TRUE(cal.parameters.k.isApprox(rig::sim::truth_calibration(paper).parameters.k, 1e-9))
      << cal.parameters.k.transpose();
  std::filesystem::remove(truth);
}

TEST(RigsimServe, BadArgumentsExitTwoWithAClearMessage) {
  // A transport it cannot open; an IMU latency out of range, or without a
  // paced clock; IMU status windows it cannot read: exit 2 and a message
  // that names it or the fix.
  for (const auto& [args, says] :
       {std::pair{"--imu bogus:x --time-scale 100", "bogus"},
        std::pair{"--imu-latency-s -1 --time-scale 100", "must be in [0, 60]"},
        std::pair{"--imu-latency-s 2 --time-scale 0", "give --time-scale > 0"},
        std::pair{"--imu-status 64", "not BITS@FROM:TO; give BITS@FROM:TO, e.g. 64@0:5"},
        std::pair{"--imu-status 0@1:2", "BITS must be an integer in 1..255"},
        std::pair{"--imu-status 1@x:2", "FROM \"x\" is not a number"},
        std::pair{"--imu-status 1@3:2", "needs 0 <= FROM < TO"}}) {
    const std::string cmd = kRigsim + " serve " + args + " --duration-s 1 2>&1";
    FILE* p = ::popen(cmd.c_str(), "r");
    ASSERT_NE(p, nullptr);
    std::string out;
    char buf[512];
    while (std::fgets(buf, sizeof buf, p)) out += buf;
    EXPECT_EQ(WEXITSTATUS(::pclose(p)), 2) << args << ": " << out;
    EXPECT_NE(out.find(says), std::string::npos) << args << ": " << out;
  }
}
