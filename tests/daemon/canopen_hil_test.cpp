// Hardware-in-loop over CANopen: rigsim serve (three emulated CiA 402 drives
// and the IMU on one socketcand bus), rigd and rigctl as separate processes
// on loopback, time scale 200, 20 s windows, 100 Hz IMU, SYNC every 5 ms.
#include <cmath>
#include <regex>

#include "hil_util.h"
#include "rig/proto/run_format.h"

namespace rig::daemon::test {
namespace {

// GIVEN the emulated rig with the paper's Table 2 errors, its turntable on CANopen
// WHEN rigctl starts the 16-step plan and watches it
// THEN the watch exits 0, the IMU stream sharing the bus has no gaps, and
//      every parameter of the systematic calibration is within 4.5 sigma of
//      the emulator's truth
TEST(CanopenHil, FullPlanCalibratesWithinSigma) {
  CanopenRig rig("co-hil-full");
  rig.start_canopen_emulator();
  rig.write_canopen_config();
  rig.start_rigd();
  ASSERT_TRUE(rig.wait_ready()) << rig.rigd->output() << rig.emulator->output();
  EXPECT_NE(rig.rigd->output().find("turntable: connected to canopen:socketcand:"),
            std::string::npos);
  EXPECT_NE(rig.rigd->output().find("CiA 402 drives: outer node 1"), std::string::npos);
  const FullPlanResult r = run_full_plan_within_sigma(rig, 150s);
  const double wall = r.wall_s, worst_z = r.worst_z;

  // The emulator's summary counts what crossed the bus.
  rig.rigd->signal(SIGTERM);
  rig.rigd->wait(10s);
  rig.emulator->signal(SIGTERM);
  ASSERT_EQ(rig.emulator->wait(10s), 0);
  const std::string elog = rig.emulator->output();
  std::smatch m;
  ASSERT_TRUE(std::regex_search(elog, m,
                                std::regex(R"(after ([0-9.]+) s wall .*CANopen drives: ([0-9]+) )"
                                           R"(frames in, ([0-9]+) out, ([0-9]+) SYNCs)")))
      << elog;
  const double emu_wall = std::stod(m[1]);
  const double syncs = std::stod(m[4]);
  std::printf(
      "CANopen HIL full plan: %.1f s wall, worst |z| %.2f; drives saw %s frames, sent %s, %.0f "
      "SYNCs (%.2f ms mean period over %.1f s)\n",
      wall, worst_z, m[2].str().c_str(), m[3].str().c_str(), syncs, 1e3 * emu_wall / syncs,
      emu_wall);
  // SYNC every 5 ms: at least 80 % of the nominal rate over the emulator's life
  EXPECT_GT(syncs, 0.8 * (emu_wall - 2.0) / 0.005);
}

// GIVEN a run in progress over CANopen
// WHEN the inner drive loses power mid-run (no heartbeat, nothing)
// THEN the run aborts naming the lost heartbeat, the data are kept, and the
//      other axes are brought to rest
TEST(CanopenHil, DriveHeartbeatLostAbortsTheRunAndStopsTheOtherAxes) {
  CanopenRig rig("co-hil-hb");
  // ~7 s wall after start at time scale 200: inside the plan
  rig.start_canopen_emulator({"--canopen-fault", "silence:inner@1400"});
  rig.write_canopen_config();
  rig.start_rigd();
  ASSERT_TRUE(rig.wait_ready()) << rig.rigd->output();
  Process watch({bin("rigctl"), "--socket", rig.socket().string(), "start", "--watch"},
                rig.dir / "watch.out");
  const auto wrc = watch.wait(120s);
  ASSERT_TRUE(wrc.has_value());
  EXPECT_EQ(*wrc, 3) << watch.output();
  EXPECT_NE(watch.output().find("heartbeat lost: node 3 (inner axis)"), std::string::npos)
      << watch.output();
  EXPECT_NE(rig.rigd->output().find("quick stop on the other axes"), std::string::npos)
      << rig.rigd->output();
  const fs::path dir = rig.runs() / newest_run_id(rig.runs());
  const json oc = final_outcome(dir);
  EXPECT_EQ(oc["state"], "aborted");
  EXPECT_NE(oc["reason"].get<std::string>().find("turntable fault: inner axis: heartbeat lost"),
            std::string::npos)
      << oc;
  const rig::Run rec = read_run(dir);
  EXPECT_GE(rec.steps.size(), 1u);
  EXPECT_LT(rec.steps.size(), 16u);
  // Outer and middle at rest: their angles do not change.
  std::this_thread::sleep_for(500ms);
  const json a0 = rig.request({{"cmd", "status"}})["rig"]["turntable"]["angles_deg"];
  std::this_thread::sleep_for(300ms);
  const json a1 = rig.request({{"cmd", "status"}})["rig"]["turntable"]["angles_deg"];
  ASSERT_TRUE(a0.is_array()) << a0;
  EXPECT_EQ(a1[0], a0[0]);
  EXPECT_EQ(a1[1], a0[1]);
}

// GIVEN a run in progress over CANopen
// WHEN the middle drive faults with EMCY 0x4310 (drive over-temperature)
// THEN rigd logs the EMCY decoded, and the run aborts with that text
TEST(CanopenHil, EmcyIsLoggedWithItsMeaningAndAbortsTheRun) {
  CanopenRig rig("co-hil-emcy");
  rig.start_canopen_emulator({"--canopen-fault", "emcy:middle:0x4310@1400"});
  rig.write_canopen_config();
  rig.start_rigd();
  ASSERT_TRUE(rig.wait_ready()) << rig.rigd->output();
  Process watch({bin("rigctl"), "--socket", rig.socket().string(), "start", "--watch"},
                rig.dir / "watch.out");
  const auto wrc = watch.wait(120s);
  ASSERT_TRUE(wrc.has_value());
  EXPECT_EQ(*wrc, 3) << watch.output();
  const std::string log = rig.rigd->output();
  EXPECT_NE(log.find("warning: turntable: node 2 (middle axis): EMCY 0x4310 excess temperature "
                     "(drive), error register 0x09"),
            std::string::npos)
      << log;
  const json oc = final_outcome(rig.runs() / newest_run_id(rig.runs()));
  EXPECT_NE(oc["reason"].get<std::string>().find(
                "turntable fault: middle axis: EMCY 0x4310 excess temperature (drive)"),
            std::string::npos)
      << oc;
}

}  // namespace
}  // namespace rig::daemon::test
