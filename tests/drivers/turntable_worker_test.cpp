// The TurntableWorker through its two protocols (Modbus on loopback TCP,
// CANopen on the in-process bus) and the driver registry: the stop lane
// pre-empts a command that waits on an axis that does not answer; a stop
// that fails while the link is down leaves the driver polling once it is
// back; a stall of the table does not turn its late answers into a link
// loss; faults arrive as protocol-neutral causes; the state says connected
// only once a whole reading is in.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <future>
#include <mutex>
#include <thread>

#include "../loopback_port.h"
#include "rig/base/units.h"
#include "rig/drivers/canopen_turntable.h"
#include "rig/drivers/modbus_turntable.h"
#include "rig/drivers/turntable_registry.h"
#include "rig/drivers/turntable_worker.h"
#include "rig/proto/canopen.h"
#include "rig/proto/modbus_map.h"
#include "rig/proto/run_format.h"
#include "rig/sim/pacer.h"
#include "rig/sim/scenario.h"
#include "rig/sim/serve/cia402_drives.h"
#include "rig/sim/serve/emulated_rig.h"
#include "rig/sim/serve/modbus_slave.h"
#include "rig/sim/serve/turntable_registry.h"
#include "test_util.h"

using namespace rig;
using namespace rig::drivers;
using namespace std::chrono_literals;
using rig::test::run;
using rig::test::wait_for;
namespace co = rig::proto::canopen;
using Clock = std::chrono::steady_clock;

namespace {

/// The emulated table behind the Modbus slave on a loopback port.
struct ModbusRig {
  sim::serve::SimTable table{sim::TurntableConfig{}, 1};
  std::mutex m;
  Clock::time_point t0 = Clock::now();
  std::string spec = "modbus-tcp:127.0.0.1:" + std::to_string(test_support::free_port());
  std::unique_ptr<sim::serve::ModbusSlave> slave;
  ModbusRig() { start(); }
  void start() {
    slave = std::make_unique<sim::serve::ModbusSlave>(
        table, m,
        [this] { return 20.0 * std::chrono::duration<double>(Clock::now() - t0).count(); },
        parse_turntable_spec(spec));
    slave->start();
  }
  void stop() {
    slave->stop();
    slave.reset();
  }
};

/// The paper scenario's table behind three emulated CiA 402 drives on virtual:NAME.
struct CanopenRig {
  sim::Scenario s = sim::load_scenario("paper");
  sim::serve::SimTable table{sim::turntable_config(s), 7};
  std::mutex m;
  sim::Pacer pacer{50.0};
  std::unique_ptr<CanTransport> bus;
  std::unique_ptr<sim::serve::Cia402Drives> drives;
  std::string name;
  explicit CanopenRig(std::string n) : name(std::move(n)) {
    pacer.start(0.0);
    bus = VirtualCanBus::get(name)->open();
    drives = std::make_unique<sim::serve::Cia402Drives>(*bus, table, m,
                                                        [this] { return pacer.sim_now(); });
    drives->start();
  }
  std::string spec() const { return "canopen:virtual:" + name + ":outer=1,middle=2,inner=3"; }
};

/// Watches a virtual bus for the first quick-stop controlword (RPDO1/2 of any node).
struct QuickStopWatch {
  std::unique_ptr<CanTransport> ep;
  explicit QuickStopWatch(const std::string& bus) : ep(VirtualCanBus::get(bus)->open()) {}
  /// Time of the first quick stop seen within `limit`, or nullopt.
  std::optional<Clock::time_point> wait(std::chrono::milliseconds limit) {
    const auto end = Clock::now() + limit;
    std::array<CanFrame, 64> f{};
    while (Clock::now() < end) {
      const size_t n = ep->receive(f, 1ms);
      for (size_t i = 0; i < n; ++i) {
        const uint32_t fn = f[i].id & 0x780;
        if ((fn == co::kCobRpdo1 || fn == co::kCobRpdo2) && f[i].len >= 2 &&
            (f[i].data[0] | f[i].data[1] << 8) == co::kCwQuickStop)
          return Clock::now();
      }
    }
    return std::nullopt;
  }
};

/// A protocol whose open() publishes a partial reading before it returns,
/// as the CANopen start-up does for the SYNC cycles before the first
/// complete one (the axes whose TPDOs have not arrived read 0).
struct PartialOpenProtocol : TurntableProtocol {
  const Turntable* worker = nullptr;
  TurntableLink* link = nullptr;
  std::atomic<int> opens{0};
  std::atomic<bool> connected_during_open{false};
  std::atomic<bool> lose_link{false};
  static constexpr double kAngle_rad = 0.25;
  std::string describe() const override { return "partial-open"; }
  std::string open(TurntableLink& l) override {
    link = &l;
    TurntableState partial;
    partial.axis[0].angle_rad = kAngle_rad;  // the middle and inner axes not read yet
    l.publish(partial, false);
    if (worker->state().connected) connected_during_open = true;
    ++opens;
    return "a table that reads its axes one by one";
  }
  void close() override {}
  void poll(Clock::time_point) override {
    if (lose_link.exchange(false)) throw LinkError("partial-open: link lost");
    TurntableState whole;
    for (auto& a : whole.axis) a.angle_rad = kAngle_rad;
    link->publish(whole, true);
    std::this_thread::sleep_for(1ms);
  }
  void execute(const TurntableCommand&) override {}
  void send_stop() override {}
};

}  // namespace

// GIVEN a protocol whose start-up publishes a reading of one axis of three
//       (the CANopen drives' TPDOs arrive one by one)
// WHEN the worker connects, and connects again after losing the link
// THEN the state never says connected while open() runs, and once it does,
//      every axis holds the whole reading (the CI once saw "connected" with
//      angles [10, 0, 0] against the drives' [10, 60, 370])
TEST(TurntableWorker, ConnectedOnlyOnceTheReadingIsWhole) {
  auto owned = std::make_unique<PartialOpenProtocol>();
  PartialOpenProtocol& proto = *owned;
  WorkerOptions o;
  o.poll_period = 2ms;
  o.backoff_initial = 5ms;
  TurntableWorker tw(std::move(owned), o);
  proto.worker = &tw;
  tw.connect();
  EXPECT_FALSE(proto.connected_during_open);
  const auto check_whole = [&](const TurntableState& s) {
    EXPECT_TRUE(s.connected);
    for (const auto& a : s.axis) EXPECT_EQ(a.angle_rad, PartialOpenProtocol::kAngle_rad);
  };
  check_whole(tw.state());

  proto.lose_link = true;
  ASSERT_TRUE(wait_for([&] { return proto.opens >= 2 && tw.state().connected; }, 2s));
  EXPECT_FALSE(proto.connected_during_open) << "connected during the reconnect's open()";
  check_whole(tw.state());
}

// GIVEN a CANopen table whose middle drive has lost power, and a move of
//       that axis waiting on an SDO answer that never comes (5 s timeout)
// WHEN stop_all is called while the move waits
// THEN the quick stops are on the bus within 100 ms (the old driver queued
//      the stop behind the move: seconds), the move fails "interrupted by
//      stop all" long before its timeout, and the driver still works
TEST(TurntableWorker, CanopenStopPreemptsACommandWaitingOnASilentDrive) {
  CanopenRig rig("tw-preempt");
  CanopenOptions o;
  o.sdo_timeout = 5000ms;
  o.heartbeat_timeout = 10000ms;  // the silent drive is not declared lost during the test
  o.log = [](const std::string&) {};
  CanopenTurntable tt(parse_canopen_spec(rig.spec()), o);
  tt.connect();
  QuickStopWatch watch(rig.name);
  rig.drives->silence(1);
  auto move = std::make_shared<std::promise<std::string>>();
  auto moved = move->get_future();
  const auto t_cmd = Clock::now();
  tt.command_position(Axis::middle, 10 * kDeg, 5 * kDeg,
                      [move](const std::string& e) { move->set_value(e); });
  std::this_thread::sleep_for(200ms);  // the move is in its SDO wait now
  const auto t_stop = Clock::now();
  auto stop = std::make_shared<std::promise<std::string>>();
  auto stopped = stop->get_future();
  tt.stop_all([stop](const std::string& e) { stop->set_value(e); });
  const auto seen = watch.wait(2000ms);
  ASSERT_TRUE(seen.has_value()) << "no quick stop on the bus within 2 s";
  const double ms = std::chrono::duration<double, std::milli>(*seen - t_stop).count();
  std::printf("CANopen: quick stop on the bus %.2f ms after stop_all while a move waits\n", ms);
  EXPECT_LT(ms, 100.0);
  ASSERT_EQ(stopped.wait_for(1s), std::future_status::ready);
  EXPECT_EQ(stopped.get(), "");
  ASSERT_EQ(moved.wait_for(2s), std::future_status::ready);
  const std::string err = moved.get();
  EXPECT_NE(err.find("stop all"), std::string::npos) << err;
  EXPECT_LT(Clock::now() - t_cmd, 3s);
  // The link is fine: the other axes still take commands.
  EXPECT_EQ(run([&](Completion c) { tt.command_rate(Axis::outer, 1 * kDeg, c); }), "");
}

// GIVEN a Modbus table whose answer to a move is lost (the move waits its
//       250 ms timeout)
// WHEN stop_all is called during that wait
// THEN the stop link carries it at once: acknowledged within 100 ms, and
//      the move and the command queued behind it fail "cancelled by stop all"
TEST(TurntableWorker, ModbusStopPreemptsACommandWaitingForAnAnswer) {
  ModbusRig rig;
  ModbusOptions o;
  o.request_retries = 0;
  ModbusTurntable tt(parse_turntable_spec(rig.spec), o);
  tt.connect();
  rig.slave->drop_next(1);
  auto move = std::make_shared<std::promise<std::string>>();
  auto moved = move->get_future();
  auto next = std::make_shared<std::promise<std::string>>();
  auto nexted = next->get_future();
  tt.command_rate(Axis::outer, 5 * kDeg, [move](const std::string& e) { move->set_value(e); });
  tt.command_rate(Axis::inner, 5 * kDeg, [next](const std::string& e) { next->set_value(e); });
  std::this_thread::sleep_for(50ms);
  const auto t_stop = Clock::now();
  EXPECT_EQ(run([&](Completion c) { tt.stop_all(c); }), "");
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t_stop).count();
  std::printf("Modbus TCP: stop acknowledged %.2f ms after stop_all while a request waits\n", ms);
  EXPECT_LT(ms, 100.0);
  ASSERT_EQ(nexted.wait_for(2s), std::future_status::ready);
  EXPECT_NE(nexted.get().find("cancelled by stop all"), std::string::npos);
  ASSERT_EQ(moved.wait_for(2s), std::future_status::ready);
  moved.get();  // a timeout (link error) or cancelled: either way not applied after the stop
  ASSERT_TRUE(wait_for([&] { return tt.state().connected; }, 5s)) << tt.state().last_error;
  EXPECT_EQ(tt.state()[Axis::inner].mode, AxisMode::off);
}

// GIVEN a connected Modbus table WHEN the table goes away and a stop is
//       sent while it is gone, THEN the stop fails "not connected" (not
//       "done"); AND WHEN the table comes back, the driver reconnects, sends
//       the stop it owes, and goes on polling and refreshing the watchdog
//       (the old driver left its urgent flag set: polls froze, watchdog lapsed)
TEST(TurntableWorker, ModbusFailedStopWhileDisconnectedDoesNotFreezeTheDriver) {
  ModbusRig rig;
  ModbusOptions o;
  o.watchdog_timeout = 500ms;
  o.backoff_initial = 20ms;
  o.backoff_max = 100ms;
  ModbusTurntable tt(parse_turntable_spec(rig.spec), o);
  tt.connect();
  rig.stop();
  ASSERT_TRUE(wait_for([&] { return !tt.state().connected; }, 5s));
  const std::string err = run([&](Completion c) { tt.stop_all(c); });
  EXPECT_NE(err.find("not connected"), std::string::npos) << err;
  rig.start();
  ASSERT_TRUE(wait_for([&] { return tt.state().connected && tt.state().reconnects > 0; }, 5s))
      << tt.state().last_error << " connected " << tt.state().connected << " reconnects "
      << tt.state().reconnects << " errors " << tt.state().errors;
  const uint64_t polls = tt.state().polls;
  std::this_thread::sleep_for(1000ms);  // twice the watchdog timeout
  EXPECT_GT(tt.state().polls, polls + 5);
  EXPECT_FALSE(tt.state().watchdog_lapsed);
  EXPECT_EQ(run([&](Completion c) { tt.command_rate(Axis::outer, 1 * kDeg, c); }), "");
}

// GIVEN a Modbus table polled back to back WHEN it stalls for 0.35 s (as
//       under SIGSTOP) and then answers every queued request late
// THEN the late answers are dropped as stale, not taken for the retry's:
//      no link error, no reconnect, commands before and after succeed
//      (the old driver: "Invalid data", link lost, the run aborted)
TEST(TurntableWorker, ModbusSurvivesA350msStallWithoutLosingTheLink) {
  ModbusRig rig;
  ModbusOptions o;
  o.poll_period = 0us;
  ModbusTurntable tt(parse_turntable_spec(rig.spec), o);
  tt.connect();
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(run([&](Completion c) { tt.command_rate(Axis::outer, (k + 1) * kDeg, c); }), "");
    rig.slave->stall_for(350);
    std::this_thread::sleep_for(20ms);
    EXPECT_EQ(run([&](Completion c) { tt.command_rate(Axis::middle, (k + 1) * kDeg, c); }), "");
    std::this_thread::sleep_for(500ms);
    const auto st = tt.state();
    EXPECT_TRUE(st.connected) << st.last_error;
    EXPECT_EQ(st.reconnects, 0u) << st.last_error;
    EXPECT_EQ(st.errors, 0u) << st.last_error;
  }
}

// GIVEN each protocol's table WHEN it reports e-stop, watchdog, drive and
//       lost-link faults THEN AxisState carries the neutral cause beside the
//       protocol's raw code and text
TEST(TurntableWorker, FaultsArriveAsProtocolNeutralCauses) {
  {
    ModbusRig rig;
    ModbusTurntable tt(parse_turntable_spec(rig.spec));
    tt.connect();
    {
      std::lock_guard lk(rig.m);
      rig.table.set_estop(true);
    }
    ASSERT_TRUE(wait_for([&] { return tt.state()[Axis::outer].fault; }, 2s));
    const auto a = tt.state()[Axis::outer];
    EXPECT_EQ(a.fault_cause, FaultCause::estop);
    EXPECT_EQ(a.fault_code, proto::mb::kFaultEstop);
    EXPECT_EQ(a.fault_text(), "estop");
  }
  {
    CanopenRig rig("tw-causes");
    CanopenOptions o;
    o.heartbeat_timeout = 300ms;
    o.log = [](const std::string&) {};
    CanopenTurntable tt(parse_canopen_spec(rig.spec()), o);
    tt.connect();
    ASSERT_EQ(run([&](Completion c) { tt.command_rate(Axis::middle, 1 * kDeg, c); }), "");
    rig.drives->raise_fault(1, 0x4310);
    ASSERT_TRUE(wait_for([&] { return tt.state()[Axis::middle].fault; }, 2s));
    EXPECT_EQ(tt.state()[Axis::middle].fault_cause, FaultCause::drive_fault);
    EXPECT_EQ(tt.state()[Axis::middle].fault_code, 0x4310);
    rig.drives->silence(2);
    ASSERT_TRUE(wait_for([&] { return tt.state()[Axis::inner].fault; }, 2s));
    EXPECT_EQ(tt.state()[Axis::inner].fault_cause, FaultCause::link_lost);
  }
  EXPECT_TRUE(fault_clearable_by_preflight(FaultCause::watchdog));
  EXPECT_FALSE(fault_clearable_by_preflight(FaultCause::estop));
  EXPECT_FALSE(fault_clearable_by_preflight(FaultCause::interlock));
}

// The driver registry and the emulator registry list the same prefixes;
// open_turntable dispatches on them; a bad string names every form.
TEST(TurntableRegistry, DriversAndEmulatorsListTheSamePrefixes) {
  EXPECT_EQ(turntable_prefixes(), sim::serve::emulated_turntable_prefixes());
  EXPECT_FALSE(turntable_prefixes().empty());
  EXPECT_NE(dynamic_cast<CanopenTurntable*>(
                open_turntable("canopen:virtual:x:outer=1,middle=2,inner=3").get()),
            nullptr);
  EXPECT_NE(dynamic_cast<ModbusTurntable*>(open_turntable("modbus-tcp:127.0.0.1:1502").get()),
            nullptr);
  EXPECT_EQ(check_turntable_spec("modbus-rtu:/dev/ttyUSB0:115200:8N1"),
            "modbus-rtu:/dev/ttyUSB0:115200:8N1");
  EXPECT_EQ(check_turntable_spec("scpi-tcp:127.0.0.1:5025"), "scpi-tcp:127.0.0.1:5025");
  try {
    open_turntable("gpib:0:1");
    FAIL();
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("unknown kind \"gpib\""), std::string::npos) << m;
    EXPECT_NE(m.find("canopen:"), std::string::npos) << m;
    EXPECT_NE(m.find("scpi-tcp:HOST:PORT"), std::string::npos) << m;
    EXPECT_NE(m.find("scpi-serial:DEVICE:BAUD"), std::string::npos) << m;
  }
}

// GIVEN rigd's response timeout in the settings (40 ms, not the 250 ms
//       default) WHEN a command's request goes unanswered THEN the registry's
//       driver gives up after that timeout (and its one retry), naming it
TEST(TurntableRegistry, TheResponseTimeoutSettingReachesTheDriver) {
  ModbusRig rig;
  TurntableSettings s;
  s.connect_attempts = 1;
  s.response_timeout = 40ms;
  auto tt = open_turntable(rig.spec, s);
  tt->connect();
  rig.slave->mute_axis(0);
  const auto t0 = Clock::now();
  const std::string e = run([&](Completion c) { tt->command_off(Axis::outer, c); });
  const auto waited = Clock::now() - t0;
  EXPECT_NE(e.find("no response within 40 ms"), std::string::npos) << e;
  EXPECT_LT(waited, 200ms);  // two tries of 40 ms, not of 250 ms
}
