// Hardware-in-loop: the emulated rig (rigsim serve --scenario paper: Modbus turntable,
// IMU on socketcand, known errors), rigd and rigctl as separate processes
// on loopback, time scale 200, 20 s windows, 100 Hz IMU.
#include <sys/socket.h>
#include <sys/un.h>

#include <cmath>

#include "daemon_test_util.h"
#include "rig/calib/run_format.h"

namespace rig::daemon::test {
namespace {

std::string newest_run(const fs::path& runs) {
  std::string best;
  for (const auto& e : fs::directory_iterator(runs))
    if (e.is_directory() && e.path().filename().string() > best) best = e.path().filename();
  return best;
}

// GIVEN the emulated rig with the paper's Table 2 errors and noise
// WHEN rigctl starts the 16-step plan and watches it
// THEN the watch exits 0, the run reads back, and every parameter of the
//      systematic calibration is within 4.5 sigma of the emulator's truth
TEST(Hil, FullPlanCalibratesWithinSigma) {
  RigFixture rig("hil-full");
  rig.start_emulator();
  rig.start_rigd();
  ASSERT_TRUE(rig.wait_ready()) << rig.rigd->output();
  const auto t0 = std::chrono::steady_clock::now();
  auto [rc, out] = rig.rigctl({"start"});
  ASSERT_EQ(rc, 0) << out;
  // One run at a time.
  const json second = rig.request({{"cmd", "start"}});
  EXPECT_EQ(second["error"], "busy") << second;
  std::tie(rc, out) = rig.rigctl({"watch"}, 120s);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(rc, 0) << out << rig.rigd->output();
  EXPECT_NE(out.find("step 16/16"), std::string::npos) << out;
  EXPECT_NE(out.find("completed"), std::string::npos) << out;
  std::printf("HIL full plan: %.1f s wall\n", wall);

  const std::string id = newest_run(rig.runs());
  const fs::path dir = rig.runs() / id;
  // Wait for the solve to land.
  for (int i = 0; i < 300 && !fs::exists(dir / "calibration.json"); ++i)
    std::this_thread::sleep_for(20ms);
  const rig::Run rec = read_run(dir);
  EXPECT_EQ(rec.steps.size(), 16u);
  EXPECT_GT(rec.table.size(), 100u);
  const Calibration cal = read_calibration(dir / "calibration.json");
  const Calibration truth = read_calibration(rig.dir / "truth.json");
  ASSERT_TRUE(cal.has_sigma);
  for (int i = 0; i < kNumParams; ++i) {
    const double z = (cal.parameters.k[i] - truth.parameters.k[i]) / cal.sigma[i];
    EXPECT_LT(std::abs(z), 4.5) << kParamNames[i] << " est " << cal.parameters.k[i] << " truth "
                                << truth.parameters.k[i] << " sigma " << cal.sigma[i];
  }
  const json cj = json::parse(slurp(dir / "calibration.json"));
  EXPECT_TRUE(cj["separated"].contains("parameters")) << cj["separated"];
  EXPECT_TRUE(fs::exists(dir / "report.txt"));
  const json oc = json::parse(slurp(dir / "outcome.json"));
  EXPECT_EQ(oc["state"], "completed");
  EXPECT_LT(oc["peak_rss_kb"].get<double>(), 64 * 1024);
  std::printf("HIL full plan: peak RSS %.0f kB, latency p50 %.0f us p99 %.0f us\n",
              oc["peak_rss_kb"].get<double>(), oc["stream"]["latency_p50_us"].get<double>(),
              oc["stream"]["latency_p99_us"].get<double>());
  EXPECT_EQ(oc["stream"]["gaps"], 0);

  // rigctl result --json prints calibration.json; runs lists it completed.
  std::tie(rc, out) = rig.rigctl({"result", "--json"});
  ASSERT_EQ(rc, 0) << out;
  EXPECT_EQ(json::parse(out)["parameters"], cj["parameters"]);
  std::tie(rc, out) = rig.rigctl({"runs", "--json"});
  ASSERT_EQ(rc, 0) << out;
  const json runs = json::parse(out);
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0]["state"], "completed");
  EXPECT_EQ(runs[0]["steps_done"], 16);
}

// GIVEN a run in its 6th step
// WHEN rigctl aborts it
// THEN watch exits non-zero, the run is marked aborted with the data kept
//      and readable, and the solve names what the 5 steps leave unobservable
TEST(Hil, AbortMidRunKeepsTheData) {
  RigFixture rig("hil-abort");
  rig.start_emulator();
  rig.start_rigd();
  ASSERT_TRUE(rig.wait_ready()) << rig.rigd->output();
  Process watch({bin("rigctl"), "--socket", rig.socket().string(), "start", "--watch"},
                rig.dir / "watch.out");
  ASSERT_TRUE(rig.wait_run([](const json& r) { return r.value("steps_done", 0) >= 5; }));
  auto [rc, out] = rig.rigctl({"abort"});
  ASSERT_EQ(rc, 0) << out;
  const auto wrc = watch.wait(30s);
  ASSERT_TRUE(wrc.has_value());
  EXPECT_EQ(*wrc, 3) << watch.output();
  EXPECT_NE(watch.output().find("aborted: requested"), std::string::npos) << watch.output();
  // Axes stopped: the turntable reports no motion shortly after.
  std::this_thread::sleep_for(300ms);
  const json st = rig.request({{"cmd", "status"}});
  const auto a0 = st["rig"]["turntable"]["angles_deg"];
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(rig.request({{"cmd", "status"}})["rig"]["turntable"]["angles_deg"], a0);

  const fs::path dir = rig.runs() / newest_run(rig.runs());
  json oc;
  for (int i = 0; i < 300; ++i) {
    oc = json::parse(slurp(dir / "outcome.json"), nullptr, false);
    if (oc.is_object() && oc.value("solve", "") != "pending") break;
    std::this_thread::sleep_for(20ms);
  }
  EXPECT_EQ(oc["state"], "aborted");
  EXPECT_EQ(oc["reason"], "requested");
  const rig::Run rec = read_run(dir);
  EXPECT_GE(rec.steps.size(), 5u);
  EXPECT_LT(rec.steps.size(), 16u);
  if (oc["solve"] == "failed") {
    EXPECT_NE(oc.value("solve_error", "").find("unobservable"), std::string::npos) << oc;
  }
  std::tie(rc, out) = rig.rigctl({"runs"});
  EXPECT_NE(out.find("aborted"), std::string::npos) << out;
  // The offline solver reads the partial run: solves or names what is unobservable.
  std::tie(rc, out) = run({bin("rigcal"), "solve", dir.string()}, rig.dir, 60s);
  EXPECT_TRUE(rc == 0 || (rc == 2 && out.find("unobservable") != std::string::npos))
      << rc << " " << out;
}

// GIVEN a run recording
// WHEN rigd is killed with SIGKILL and started again
// THEN the data up to the last second reads back and the run is listed as
//      interrupted
TEST(Hil, KillNineThenRestartListsInterrupted) {
  RigFixture rig("hil-kill");
  rig.start_emulator();
  rig.start_rigd();
  ASSERT_TRUE(rig.wait_ready()) << rig.rigd->output();
  auto [rc, out] = rig.rigctl({"start"});
  ASSERT_EQ(rc, 0) << out;
  ASSERT_TRUE(rig.wait_run([](const json& r) { return r.value("steps_done", 0) >= 3; }));
  const json st = rig.request({{"cmd", "status"}});
  const int steps_seen = st["run"]["steps_done"];
  const double t_seen = st["run"]["sensor_time_s"];
  const double scale = st["rig"]["imu"]["time_scale"];
  rig.rigd->signal(SIGKILL);
  ASSERT_TRUE(rig.rigd->wait(5s).has_value());
  const fs::path dir = rig.runs() / newest_run(rig.runs());
  EXPECT_FALSE(fs::exists(dir / "outcome.json"));
  const rig::Run rec = read_run(dir);
  ASSERT_FALSE(rec.imu.empty());
  // Flushed at least every second (wall): at most `scale` sensor seconds lost.
  EXPECT_GT(rec.imu.back().t_s, t_seen - 1.0 * scale);
  // A step row is flushed as it is written; the newest may still be in flight.
  EXPECT_GE(static_cast<int>(rec.steps.size()), steps_seen - 1);

  rig.start_rigd({}, "rigd2.log");
  ASSERT_TRUE(rig.wait_ready()) << rig.rigd->output();
  std::tie(rc, out) = rig.rigctl({"runs", "--json"});
  ASSERT_EQ(rc, 0) << out;
  const json runs = json::parse(out);
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0]["state"], "interrupted");
}

// GIVEN a run in a rotation
// WHEN the e-stop line of the emulated table is asserted
// THEN the run aborts with reason "estop", the axes stop, data kept
TEST(Hil, EstopMidRotationAborts) {
  RigFixture rig("hil-estop");
  rig.start_emulator();
  rig.start_rigd();
  ASSERT_TRUE(rig.wait_ready()) << rig.rigd->output();
  Process watch(
      {bin("rigctl"), "--socket", rig.socket().string(), "start", "--rate", "0.5", "--watch"},
      rig.dir / "watch.out");
  ASSERT_TRUE(rig.wait_run([](const json& r) {
    return r.value("phase", "") == "rotate" && r.value("steps_done", 0) >= 1;
  }));
  rig.emulator->signal(SIGUSR1);
  const auto wrc = watch.wait(30s);
  ASSERT_TRUE(wrc.has_value());
  EXPECT_EQ(*wrc, 3) << watch.output();
  EXPECT_NE(watch.output().find("aborted: estop"), std::string::npos) << watch.output();
  const fs::path dir = rig.runs() / newest_run(rig.runs());
  const json oc = json::parse(slurp(dir / "outcome.json"));
  EXPECT_EQ(oc["reason"], "estop");
  EXPECT_EQ(oc["phase_at_end"], "rotate");
  const rig::Run rec = read_run(dir);
  EXPECT_GE(rec.steps.size(), 1u);
}

}  // namespace
}  // namespace rig::daemon::test
