#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <future>
#include <mutex>

#include "rig/base/units.h"
#include "rig/drivers/error.h"
#include "rig/drivers/gpio.h"
#include "rig/drivers/modbus_turntable.h"
#include "rig/drivers/safety.h"
#include "rig/proto/modbus_map.h"
#include "rig/sim/serve/emulated_rig.h"
#include "rig/sim/serve/modbus_slave.h"
#include "test_util.h"

using namespace rig::drivers;
using namespace std::chrono_literals;
using rig::kArcsec;
using rig::kDeg;
using rig::sim::serve::ModbusSlave;
using rig::sim::serve::SimTable;
using rig::test::test_port;
using rig::test::wait_for;

namespace {
constexpr double kTimeScale = 20.0;

/// The emulated table (rig::sim::Turntable, default configuration) served
/// on loopback (or a given transport).
struct Rig {
  SimTable table{rig::sim::TurntableConfig{}, 1};
  std::mutex m;
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  std::string spec;
  std::unique_ptr<ModbusSlave> slave;
  explicit Rig(std::string s, rig::proto::WordOrder o = rig::proto::WordOrder::high_first)
      : spec(std::move(s)) {
    slave = std::make_unique<ModbusSlave>(
        table, m,
        [this] {
          return kTimeScale *
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        },
        parse_turntable_spec(spec), rig::sim::serve::SlaveOptions{o, 1});
    slave->start();
  }
  rig::sim::serve::AxisReading axis(int a) {
    std::lock_guard lk(m);
    return table.axis(a);
  }
};

std::string tcp_spec(int salt) {
  return "modbus-tcp:127.0.0.1:" + std::to_string(test_port(salt));
}

/// Runs a command and waits for its completion text ("" = ok).
template <class F>
std::string run(F&& f) {
  auto p = std::make_shared<std::promise<std::string>>();
  auto fut = p->get_future();
  f([p](const std::string& e) { p->set_value(e); });
  if (fut.wait_for(5s) != std::future_status::ready) return "completion never came";
  return fut.get();
}
}  // namespace

TEST(ModbusTurntable, ConnectsIdentifiesAndMovesOverTcp) {
  // GIVEN the emulated table on loopback TCP
  Rig rig(tcp_spec(10));
  ModbusTurntable tt(parse_turntable_spec(rig.spec));
  tt.connect();
  EXPECT_NE(tt.identification().find("protocol 1.0"), std::string::npos);
  // WHEN the outer axis is sent to 30 deg and the inner axis turns at 5 deg/s
  EXPECT_EQ(run([&](Completion c) { tt.command_position(Axis::outer, 30 * kDeg, 10 * kDeg, c); }),
            "");
  EXPECT_EQ(run([&](Completion c) { tt.command_rate(Axis::inner, -5 * kDeg, c); }), "");
  // THEN the polled state shows in_position at 30 deg within 0.1 arcsec, and at_rate
  ASSERT_TRUE(wait_for([&] { return tt.state()[Axis::outer].in_position; }, 5s));
  EXPECT_NEAR(tt.state()[Axis::outer].angle_rad, 30 * kDeg, 0.1 * kArcsec);
  ASSERT_TRUE(wait_for([&] { return tt.state()[Axis::inner].at_rate; }, 5s));
  EXPECT_NEAR(tt.state()[Axis::inner].rate_rad_s, -5 * kDeg, 1e-3 * kDeg);
  EXPECT_EQ(tt.state()[Axis::inner].mode, AxisMode::rate);
  // AND stop_all brings everything to rest
  EXPECT_EQ(run([&](Completion c) { tt.stop_all(c); }), "");
  ASSERT_TRUE(wait_for([&] { return !tt.state()[Axis::inner].moving; }, 5s));
  EXPECT_GT(tt.state().table_time_s, 0.0);
}

TEST(ModbusTurntable, LowFirstWordOrderWorksAndAMismatchIsRefused) {
  Rig rig(tcp_spec(11), rig::proto::WordOrder::low_first);
  ModbusOptions o;
  o.word_order = rig::proto::WordOrder::low_first;
  ModbusTurntable good(parse_turntable_spec(rig.spec), o);
  good.connect();
  EXPECT_EQ(
      run([&](Completion c) { good.command_position(Axis::middle, -90 * kDeg, 20 * kDeg, c); }),
      "");
  ASSERT_TRUE(wait_for([&] { return good.state()[Axis::middle].in_position; }, 5s));
  EXPECT_NEAR(good.state()[Axis::middle].angle_rad, -90 * kDeg, 0.1 * kArcsec);
  ModbusTurntable bad(parse_turntable_spec(rig.spec));
  try {
    bad.connect();
    FAIL();
  } catch (const DriverError& e) {
    EXPECT_NE(std::string(e.what()).find("word order mismatch"), std::string::npos) << e.what();
  }
}

TEST(ModbusTurntable, RefusedConnectionGivesUpAfterBoundedRetries) {
  ModbusOptions o;
  o.connect_attempts = 3;
  o.backoff_initial = 20ms;
  ModbusTurntable tt(parse_turntable_spec(tcp_spec(12)), o);
  const auto t0 = std::chrono::steady_clock::now();
  try {
    tt.connect();
    FAIL();
  } catch (const DriverError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("cannot connect"), std::string::npos) << m;
    EXPECT_NE(m.find("gave up after 3 attempts"), std::string::npos) << m;
  }
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 3s);
  // Commands before a connection fail at once, clearly.
  EXPECT_NE(run([&](Completion c) { tt.stop_all(c); }).find("not connected"), std::string::npos);
}

TEST(ModbusTurntable, ExceptionResponsesAreClearAndKeepTheLink) {
  Rig rig(tcp_spec(13));
  ModbusTurntable tt(parse_turntable_spec(rig.spec));
  tt.connect();
  {
    std::lock_guard lk(rig.m);
    rig.table.set_estop(true);
  }
  const std::string err = run([&](Completion c) { tt.command_rate(Axis::outer, 1 * kDeg, c); });
  EXPECT_NE(err.find("slave exception"), std::string::npos) << err;
  EXPECT_NE(err.find("motion refused"), std::string::npos) << err;
  const std::string bad = run([&](Completion c) { tt.command_rate(Axis::outer, 1000 * kDeg, c); });
  EXPECT_NE(bad.find("slave exception"), std::string::npos) << bad;
  ASSERT_TRUE(wait_for([&] { return tt.state().estop; }, 2s));
  EXPECT_TRUE(tt.state().connected);
  EXPECT_EQ(tt.state()[Axis::outer].fault_text(), "estop");
}

TEST(ModbusTurntable, TimeoutsAreRetriedThenReportedAndTheLinkRecovers) {
  Rig rig(tcp_spec(14));
  ModbusOptions o;
  o.response_timeout = 100ms;
  o.request_retries = 1;
  o.backoff_initial = 20ms;
  ModbusTurntable tt(parse_turntable_spec(rig.spec), o);
  tt.connect();
  // One lost answer: the retry succeeds.
  rig.slave->drop_next(1);
  EXPECT_EQ(run([&](Completion c) { tt.command_off(Axis::outer, c); }), "");
  // Many lost answers: a clear timeout, then the driver reconnects by itself.
  rig.slave->drop_next(2);
  std::string err;
  for (int i = 0; i < 5 && err.empty(); ++i)
    err = run([&](Completion c) { tt.command_off(Axis::outer, c); });
  EXPECT_NE(err.find("no response within 100 ms"), std::string::npos) << err;
  ASSERT_TRUE(wait_for([&] { return tt.state().connected && tt.state().reconnects > 0; }, 5s));
  EXPECT_EQ(run([&](Completion c) { tt.command_off(Axis::outer, c); }), "");
}

TEST(ModbusTurntable, WatchdogLapseStopsAllAxes) {
  Rig rig(tcp_spec(15));
  {
    ModbusOptions o;
    o.watchdog_timeout = 200ms;
    ModbusTurntable tt(parse_turntable_spec(rig.spec), o);
    tt.connect();
    EXPECT_EQ(run([&](Completion c) { tt.command_rate(Axis::outer, 10 * kDeg, c); }), "");
    EXPECT_EQ(run([&](Completion c) { tt.command_rate(Axis::middle, -10 * kDeg, c); }), "");
    ASSERT_TRUE(wait_for([&] { return rig.axis(0).mode == rig::proto::mb::kModeRate; }, 2s));
    std::this_thread::sleep_for(300ms);  // refreshed all along: still turning
    EXPECT_EQ(rig.axis(0).mode, rig::proto::mb::kModeRate);
  }  // the master goes away; nobody refreshes
  ASSERT_TRUE(
      wait_for([&] { return rig.axis(0).fault_code == rig::proto::mb::kFaultWatchdog; }, 2s));
  EXPECT_EQ(rig.axis(0).mode, rig::proto::mb::kModeOff);
  EXPECT_EQ(rig.axis(1).fault_code, rig::proto::mb::kFaultWatchdog);
  ASSERT_TRUE(wait_for([&] { return !(rig.axis(0).status_bits & rig::proto::mb::kStMoving); }, 5s));
  // A new master sees the lapse and must clear it before moving.
  ModbusTurntable tt(parse_turntable_spec(rig.spec));
  tt.connect();
  EXPECT_TRUE(tt.state().watchdog_lapsed);
  EXPECT_NE(
      run([&](Completion c) { tt.command_rate(Axis::outer, 1 * kDeg, c); }).find("motion refused"),
      std::string::npos);
  EXPECT_EQ(run([&](Completion c) { tt.clear_faults(c); }), "");
  EXPECT_EQ(run([&](Completion c) { tt.command_rate(Axis::outer, 1 * kDeg, c); }), "");
}

TEST(ModbusTurntable, EstopAssertedMidMoveStopsAllAxes) {
  // GIVEN two axes turning and an emulated e-stop line watched by the guard
  Rig rig(tcp_spec(16));
  ModbusTurntable tt(parse_turntable_spec(rig.spec));
  tt.connect();
  EmulatedGpio gpio;
  SafetyGuard guard(gpio, tt);
  EXPECT_EQ(run([&](Completion c) { tt.command_rate(Axis::outer, 10 * kDeg, c); }), "");
  EXPECT_EQ(run([&](Completion c) { tt.command_position(Axis::inner, 720 * kDeg, 20 * kDeg, c); }),
            "");
  ASSERT_TRUE(wait_for(
      [&] { return tt.state()[Axis::inner].moving && tt.state()[Axis::outer].moving; }, 5s));
  EXPECT_EQ(guard.poll(true), SafetyTrip::none);
  EXPECT_TRUE(gpio.ready());
  // WHEN the e-stop is pressed mid-move
  gpio.set_estop(true);
  EXPECT_EQ(guard.poll(true), SafetyTrip::estop);
  // THEN ready drops and every axis comes to rest, mode off
  EXPECT_FALSE(gpio.ready());
  ASSERT_TRUE(wait_for(
      [&] {
        const auto s = tt.state();
        return !s[Axis::outer].moving && !s[Axis::inner].moving &&
               s[Axis::outer].mode == AxisMode::off && s[Axis::inner].mode == AxisMode::off;
      },
      5s));
  EXPECT_EQ(guard.stops_sent(), 1u);
}

TEST(ModbusTurntable, RtuOverAPtyPair) {
  // GIVEN two linked ptys from socat, the slave on one end
  const std::string dir = "/tmp/rig-rtu-" + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  const std::string a = dir + "/a", b = dir + "/b";
  const pid_t pid = fork();
  if (pid == 0) {
    execlp("socat", "socat", ("pty,raw,echo=0,link=" + a).c_str(),
           ("pty,raw,echo=0,link=" + b).c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  ASSERT_TRUE(
      wait_for([&] { return std::filesystem::exists(a) && std::filesystem::exists(b); }, 5s))
      << "socat did not create the pty pair";
  {
    Rig rig("modbus-rtu:" + a + ":115200:8N1");
    ModbusOptions o;
    o.response_timeout = 500ms;
    ModbusTurntable tt(parse_turntable_spec("modbus-rtu:" + b + ":115200:8N1"), o);
    tt.connect();
    EXPECT_EQ(
        run([&](Completion c) { tt.command_position(Axis::middle, 45 * kDeg, 20 * kDeg, c); }), "");
    ASSERT_TRUE(wait_for([&] { return tt.state()[Axis::middle].in_position; }, 10s));
    EXPECT_NEAR(tt.state()[Axis::middle].angle_rad, 45 * kDeg, 0.1 * kArcsec);
  }
  kill(pid, SIGTERM);
  waitpid(pid, nullptr, 0);
  std::filesystem::remove_all(dir);
}

// GIVEN the emulated table on loopback Modbus TCP
// WHEN the driver polls back to back, then at a set period
// THEN it reaches the rate rigd needs for table.csv at a high time scale
//      (throughput printed), and set_poll_period() takes effect at once
TEST(ModbusTurntable, PollThroughputOverLoopbackAndSetPollPeriod) {
  Rig rig(tcp_spec(47));
  ModbusOptions o;
  o.poll_period = std::chrono::milliseconds(20);
  ModbusTurntable tt(parse_turntable_spec(rig.spec), o);
  tt.connect();
  auto polls_over = [&tt](std::chrono::milliseconds span) {
    const uint64_t p0 = tt.state().polls;
    const auto t0 = std::chrono::steady_clock::now();
    std::this_thread::sleep_for(span);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return static_cast<double>(tt.state().polls - p0) / s;
  };
  const double slow = polls_over(500ms);
  tt.set_poll_period(std::chrono::microseconds(0));
  const double fast = polls_over(1000ms);
  tt.set_poll_period(std::chrono::milliseconds(20));
  std::this_thread::sleep_for(50ms);
  const double back = polls_over(500ms);
  // One poll = 4 reads (global block, three axis blocks); the watchdog write
  // rides along at most every tenth of its timeout.
  std::printf(
      "Modbus TCP loopback: %.0f polls/s back to back (%.0f requests/s, %.1f us per poll); "
      "%.1f polls/s at 20 ms, %.1f after going back\n",
      fast, 4 * fast + 10, 1e6 / fast, slow, back);
  EXPECT_NEAR(slow, 50.0, 10.0);
  EXPECT_NEAR(back, 50.0, 10.0);
  // Not a benchmark: a floor that still fails if back-to-back polling is
  // broken (Debug + sanitizers on two shared cores stay above it).
  EXPECT_GT(fast, 4 * slow);
  EXPECT_EQ(tt.state().errors, 0u);
}
