// The fault matrix (issue 12): one cell per fault, each a short run of the
// emulated rig (rigsim serve --status-out, rigd, loopback, time scale 100)
// faulted in a given phase. Every cell checks the table as the emulator
// sees it (stopped where it should be), the run's outcome.json (true to
// what happened), the data recorded (at most 1 s of sensor time lost), and
// the recovery (rigd answers status, the next run completes). Each prints
// its row of the matrix ("FAULT MATRIX | cell | outcome | lost | recovery |
// time"). Run under ASan+UBSan (setup.sh test: the build-asan tree).
#include "fault_rig.h"

namespace rig::fault::test {
namespace {

double sensor_t(const json& run_status) {
  return run_status.value("sensor_time_s", NAN);
}

std::string outcome_text(const json& oc) {
  if (!oc.is_object()) return "no outcome.json";
  std::string s = oc.value("state", "?");
  if (!oc.value("reason", "").empty()) s += ": " + oc.value("reason", "");
  if (oc.contains("abort_stop"))
    s += oc["abort_stop"].value("stop_acked", false) ? " (stop acked)" : " (stop FAILED)";
  return s;
}

bool contains(const std::string& s, const std::string& what) {
  return s.find(what) != std::string::npos;
}

/// The short plan ran to its end: outer and inner 90 deg from zero, in
/// position, nothing moving, no stop commanded.
void expect_plan_end_pose(const json& view) {
  ASSERT_TRUE(view.is_object());
  EXPECT_TRUE(axes_at_rest(view)) << view.dump();
  EXPECT_NEAR(view["axes"][0].value("angle_deg", 0.0), 90.0, 0.1) << view.dump();
  EXPECT_NEAR(view["axes"][1].value("angle_deg", 1.0), 0.0, 0.1) << view.dump();
  EXPECT_NEAR(view["axes"][2].value("angle_deg", 0.0), 90.0, 0.1) << view.dump();
  EXPECT_EQ(view.value("stops_commanded", -1), 0) << view.dump();
}

/// An aborted run's stop. Acknowledged: the table counted a commanded stop
/// after the fault. Failed: the error is recorded, and the table stops all
/// the same, by the stop rigd owes it once the link is back or by its own
/// watchdog (fault code 3). Either way the table comes to rest.
void expect_stopped_after_abort(FaultRig& rig, const json& oc, double fault_t_s) {
  ASSERT_TRUE(oc.contains("abort_stop")) << oc.dump(2);
  const bool acked = oc["abort_stop"].value("stop_acked", false);
  auto stopped = [&](const json& v) {
    bool watchdog = false;
    for (const auto& a : v["axes"]) watchdog = watchdog || a.value("fault_code", 0) == 3;
    return axes_at_rest(v) && v.value("t_s", 0.0) > fault_t_s &&
           (v.value("stops_commanded", 0) >= 1 || (!acked && watchdog));
  };
  const auto t0 = std::chrono::steady_clock::now();
  json view = rig.table_view();
  for (int i = 0; i < 1000 && !(view.is_object() && stopped(view)); ++i) {
    std::this_thread::sleep_for(10ms);
    view = rig.table_view();
  }
  ASSERT_TRUE(view.is_object()) << rig.emulator->output();
  EXPECT_TRUE(stopped(view)) << view.dump() << rig.rigd->output();
  std::printf(
      "FAULT MATRIX: the table at rest %.2f s (wall) after the run's end: %s\n",
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
      view.value("stops_commanded", 0) >= 1 ? "stopped by rigd" : "stopped by its watchdog");
  if (acked)
    EXPECT_GE(view.value("last_stop_commanded_t_s", 0.0), fault_t_s) << view.dump();
  else
    EXPECT_FALSE(oc["abort_stop"].value("stop_error", "").empty()) << oc.dump(2);
}

/// Sensor time lost at the end of an aborted run: from imu.csv's last row
/// to the later of the fault and the recording's end (outcome.json
/// ended_t_s): at most 1 s.
double lost_at_end(const ImuRecord& imu, const json& oc, double fault_t_s) {
  const double ended = oc.value("ended_t_s", NAN);
  EXPECT_TRUE(std::isfinite(ended)) << oc.dump(2);
  EXPECT_TRUE(std::isfinite(imu.last_t_s)) << "imu.csv has no complete row";
  const double lost = std::max(0.0, std::max(fault_t_s, ended) - imu.last_t_s);
  EXPECT_LE(lost, 1.0) << "fault at " << fault_t_s << " s, the recording ended at " << ended
                       << " s, imu.csv ends at " << imu.last_t_s << " s";
  return lost;
}

/// Starts the short plan and waits for its first rotation; `fault_t_s`: the
/// sensor time rigd reports then, just before the fault.
void run_into_rotation(FaultRig& rig, double& fault_t_s) {
  ASSERT_TRUE(rig.start_short(10, 10).value("ok", false));
  const json st = rig.wait_phase("rotate");
  ASSERT_FALSE(st.is_null()) << rig.rigd->output();
  fault_t_s = sensor_t(st);
}

/// The emulator stopped answering (frozen or gone): the reason names the
/// link rigd noticed first.
void expect_a_lost_link(const json& oc) {
  const std::string reason = oc.value("reason", "");
  EXPECT_TRUE(contains(reason, "imu dropout") || contains(reason, "turntable: link lost"))
      << oc.dump(2);
}

// ---- the table stalls (SIGSTOP, SIGCONT of the emulator) ----------------------

// GIVEN a run in a rotation
// WHEN the emulator (table and IMU) stalls for 0.3 s
// THEN the run rides it out: completed, no sensor time missing, the table at
//      the plan's end pose
TEST(FaultMatrix, TableStall0_3sIsRiddenOut) {
  FaultRig rig("stall-short");
  ASSERT_NO_FATAL_FAILURE(rig.up());
  double fault_t = NAN;
  ASSERT_NO_FATAL_FAILURE(run_into_rotation(rig, fault_t));
  rig.stall_emulator(300ms);
  const json end = rig.wait_end();
  const json oc = rig.outcome();
  EXPECT_EQ(oc.value("state", ""), "completed") << oc.dump(2) << rig.rigd->output();
  const ImuRecord imu = rig.imu();
  EXPECT_LE(imu.missing_s, 1.0);
  expect_plan_end_pose(rig.table_view_after(sensor_t(end)));
  rig.expect_recovery("table stall 0.3 s", outcome_text(oc), imu.missing_s);
}

// GIVEN a run in a rotation
// WHEN the emulator stalls for 3 s
// THEN the run aborts naming the silent link, the stop is recorded as sent
//      or failed as it was, the table is at rest once it runs again (the
//      stop rigd owes it, or its watchdog), the data up to the stall is kept
TEST(FaultMatrix, TableStall3sAbortsAndRecovers) {
  FaultRig rig("stall-long");
  ASSERT_NO_FATAL_FAILURE(rig.up());
  double fault_t = NAN;
  ASSERT_NO_FATAL_FAILURE(run_into_rotation(rig, fault_t));
  rig.stall_emulator(3s);
  ASSERT_FALSE(rig.wait_end().is_null());
  const json oc = rig.outcome();
  EXPECT_EQ(oc.value("state", ""), "aborted") << oc.dump(2);
  expect_a_lost_link(oc);
  expect_stopped_after_abort(rig, oc, fault_t);
  const double lost = lost_at_end(rig.imu(), oc, fault_t);
  rig.expect_recovery("table stall 3 s", outcome_text(oc), lost);
}

// ---- a link gone and back ------------------------------------------------------

// GIVEN a run in a rotation
// WHEN the emulator is killed and started again on the same ports 1 s later
// THEN the run aborts naming a lost link, its stop is not claimed as
//      acknowledged, the new table stays at rest (nothing replayed), data kept
TEST(FaultMatrix, TableGoneAndBack) {
  FaultRig rig("table-gone");
  ASSERT_NO_FATAL_FAILURE(rig.up());
  double fault_t = NAN;
  ASSERT_NO_FATAL_FAILURE(run_into_rotation(rig, fault_t));
  rig.emulator->signal(SIGKILL);
  ASSERT_TRUE(rig.emulator->wait(5s).has_value());
  ASSERT_FALSE(rig.wait_end().is_null());
  std::this_thread::sleep_for(1s);
  fs::remove(rig.dir / "truth.json");
  fs::remove(rig.table_status());
  rig.start_serving();
  const json oc = rig.outcome();
  EXPECT_EQ(oc.value("state", ""), "aborted") << oc.dump(2);
  expect_a_lost_link(oc);
  ASSERT_TRUE(oc.contains("abort_stop")) << oc.dump(2);
  EXPECT_FALSE(oc["abort_stop"].value("stop_acked", true)) << oc.dump(2);  // nobody to ack it
  ASSERT_TRUE(rig.wait_ready_is(true, 20s)) << rig.rigd->output();
  const json view = rig.table_view_after(1.0);
  EXPECT_TRUE(axes_at_rest(view)) << view.dump();
  for (const auto& a : view["axes"]) EXPECT_EQ(a.value("mode", ""), "off") << view.dump();
  const double lost = lost_at_end(rig.imu(), oc, fault_t);
  rig.expect_recovery("table gone and back", outcome_text(oc), lost);
}

// GIVEN a run in a rotation, the IMU's socketcand link through a proxy
// WHEN the IMU link is cut (the table still answers) and restored 1 s later
// THEN the run aborts "imu dropout", the stop is acknowledged and the table
//      took it, the data up to the cut is kept, the link comes back
TEST(FaultMatrix, ImuGoneAndBack) {
  FaultRig rig("imu-gone");
  rig.proxy_imu = true;
  ASSERT_NO_FATAL_FAILURE(rig.up());
  double fault_t = NAN;
  ASSERT_NO_FATAL_FAILURE(run_into_rotation(rig, fault_t));
  rig.imu_link->cut();
  ASSERT_FALSE(rig.wait_end().is_null());
  const json oc = rig.outcome();
  EXPECT_EQ(oc.value("state", ""), "aborted") << oc.dump(2);
  EXPECT_TRUE(contains(oc.value("reason", ""), "imu dropout")) << oc.dump(2);
  ASSERT_TRUE(oc.contains("abort_stop")) << oc.dump(2);
  EXPECT_TRUE(oc["abort_stop"].value("stop_acked", false)) << oc.dump(2);
  expect_stopped_after_abort(rig, oc, fault_t);
  std::this_thread::sleep_for(1s);
  rig.imu_link->restore();
  const double lost = lost_at_end(rig.imu(), oc, fault_t);
  rig.expect_recovery("IMU gone and back", outcome_text(oc), lost);
}

// GIVEN a run in a rotation, the GPIO lines (rig-gpio/1) through a proxy
// WHEN the GPIO link is cut (table and IMU still answer) and restored 1 s later
// THEN the run aborts, fail-safe, as for an e-stop (the stop acknowledged, the
//      table at rest) but names the cause: "GPIO link lost: sim:...: WHY";
//      the data up to the cut is kept, the link comes back, the next run runs
TEST(FaultMatrix, GpioGoneAndBack) {
  FaultRig rig("gpio-gone");
  rig.gpio_port = free_port();
  rig.proxy_gpio = true;
  ASSERT_NO_FATAL_FAILURE(rig.up());
  double fault_t = NAN;
  ASSERT_NO_FATAL_FAILURE(run_into_rotation(rig, fault_t));
  rig.gpio_link->cut();
  ASSERT_FALSE(rig.wait_end().is_null());
  const json oc = rig.outcome();
  EXPECT_EQ(oc.value("state", ""), "aborted") << oc.dump(2);
  const std::string reason = oc.value("reason", "");
  EXPECT_EQ(reason.rfind("GPIO link lost: sim:", 0), 0u) << oc.dump(2);
  EXPECT_NE(reason, "estop") << oc.dump(2);
  ASSERT_TRUE(oc.contains("abort_stop")) << oc.dump(2);
  EXPECT_TRUE(oc["abort_stop"].value("stop_acked", false)) << oc.dump(2);
  expect_stopped_after_abort(rig, oc, fault_t);
  std::this_thread::sleep_for(1s);
  rig.gpio_link->restore();
  const double lost = lost_at_end(rig.imu(), oc, fault_t);
  rig.expect_recovery("GPIO link gone and back", outcome_text(oc), lost);
}

// ---- garbage on a link ---------------------------------------------------------

/// A run with garbage injected towards rigd on one link mid-rotation: the
/// link's driver drops it, the run completes with nothing missing.
void garbage_cell(FaultRig& rig, LinkProxy& link, const std::string& garbage,
                  const std::string& cell) {
  double fault_t = NAN;
  ASSERT_NO_FATAL_FAILURE(run_into_rotation(rig, fault_t));
  link.inject(garbage);
  const json end = rig.wait_end();
  EXPECT_TRUE(link.injected());
  const json oc = rig.outcome();
  EXPECT_EQ(oc.value("state", ""), "completed") << oc.dump(2) << rig.rigd->output();
  const ImuRecord imu = rig.imu();
  EXPECT_LE(imu.missing_s, 1.0);
  expect_plan_end_pose(rig.table_view_after(sensor_t(end)));
  rig.expect_recovery(cell, outcome_text(oc), imu.missing_s);
}

constexpr char kGarbageBytes[] = "\x00\x13\xfe\xff\x7f\x80garbage\r\n\x01\x02";
const std::string kBinaryGarbage(kGarbageBytes, sizeof kGarbageBytes - 1);

TEST(FaultMatrix, GarbageOnTheTurntableLink) {
  FaultRig rig("garbage-table");
  rig.proxy_table = true;
  ASSERT_NO_FATAL_FAILURE(rig.up());
  garbage_cell(rig, *rig.table_link, kBinaryGarbage + kBinaryGarbage, "garbage on the turntable");
}

TEST(FaultMatrix, GarbageOnTheImuLink) {
  FaultRig rig("garbage-imu");
  rig.proxy_imu = true;
  ASSERT_NO_FATAL_FAILURE(rig.up());
  garbage_cell(rig, *rig.imu_link, kBinaryGarbage + "< frame zz >< bogus 1 2 >< frame 0 x >",
               "garbage on the IMU (socketcand)");
}

TEST(FaultMatrix, GarbageOnTheGpioLink) {
  FaultRig rig("garbage-gpio");
  rig.gpio_port = free_port();
  rig.proxy_gpio = true;
  ASSERT_NO_FATAL_FAILURE(rig.up());
  garbage_cell(rig, *rig.gpio_link, kBinaryGarbage + "\nstate seq=x estop=7\nstate\n",
               "garbage on the GPIO lines");
}

// ---- rigd killed (SIGKILL) in every phase, then started again -------------------

/// The last dwell end in steps.csv (NaN: none).
double last_dwell_end_s(const fs::path& steps_csv) {
  std::ifstream in(steps_csv);
  std::string line, last;
  std::getline(in, line);  // header
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  const auto comma = last.rfind(',');
  return comma == std::string::npos ? NAN : std::strtod(last.c_str() + comma + 1, nullptr);
}

void kill_rigd_in(const std::string& phase) {
  FaultRig rig("kill-" + phase);
  if (phase == "preflight") rig.preflight_s = 30;  // 0.3 s wall to be caught in
  ASSERT_NO_FATAL_FAILURE(rig.up());
  ASSERT_TRUE(rig.start_short(10, 10).value("ok", false));
  double fault_t = NAN;
  if (phase == "solve") {
    // Caught when the end-of-run outcome (solve pending) lands.
    for (int i = 0; i < 30000 && !fs::exists(rig.run_dir() / "outcome.json"); ++i)
      std::this_thread::sleep_for(1ms);
    ASSERT_TRUE(fs::exists(rig.run_dir() / "outcome.json"));
  } else {
    const json st = rig.wait_phase(phase);
    ASSERT_FALSE(st.is_null()) << rig.rigd->output();
    fault_t = sensor_t(st);
  }
  rig.rigd->signal(SIGKILL);
  ASSERT_TRUE(rig.rigd->wait(5s).has_value());
  const json at_kill = json::parse(slurp(rig.run_dir() / "outcome.json"), nullptr, false);
  if (phase == "solve") {
    ASSERT_TRUE(at_kill.is_object());
    EXPECT_EQ(at_kill.value("state", ""), "completed");
    fault_t = last_dwell_end_s(rig.run_dir() / "steps.csv");  // the recording's end
  } else {
    EXPECT_TRUE(at_kill.is_discarded()) << at_kill.dump();  // no outcome claimed
  }
  // Nobody refreshes the table's watchdog (1 s): it stops every axis itself.
  std::this_thread::sleep_for(1500ms);
  const json view = rig.table_view_after(fault_t);
  EXPECT_TRUE(axes_at_rest(view)) << view.dump();
  for (const auto& a : view["axes"]) EXPECT_EQ(a.value("fault_code", 0), 3) << view.dump();
  const double lost = std::max(0.0, fault_t - rig.imu().last_t_s);
  EXPECT_LE(lost, 1.0) << "fault at " << fault_t << " s";

  rig.start_rigd({}, "rigd2.log");
  ASSERT_TRUE(rig.wait_ready()) << rig.rigd->output();
  auto [rc, out] = rig.rigctl({"runs", "--json"});
  ASSERT_EQ(rc, 0) << out;
  const json runs = json::parse(out);
  ASSERT_EQ(runs.size(), 1u) << out;
  std::string state = runs[0].value("state", "");
  if (phase == "solve") {
    EXPECT_EQ(state, "completed") << out;
    const json oc = json::parse(slurp(rig.run_dir() / "outcome.json"), nullptr, false);
    // Not "pending": no solve is running any more.
    EXPECT_NE(oc.value("solve", ""), "pending") << oc.dump(2);
    state += ", solve " + oc.value("solve", "?");
  } else {
    EXPECT_EQ(state, "interrupted") << out;
  }
  rig.expect_recovery("rigd kill -9 in " + phase, state, lost);
}

TEST(FaultMatrix, RigdKilledInPreflight) {
  kill_rigd_in("preflight");
}
TEST(FaultMatrix, RigdKilledInAlignment) {
  kill_rigd_in("align");
}
TEST(FaultMatrix, RigdKilledInRotation) {
  kill_rigd_in("rotate");
}
TEST(FaultMatrix, RigdKilledInDwell) {
  kill_rigd_in("dwell");
}
TEST(FaultMatrix, RigdKilledInTheSolve) {
  kill_rigd_in("solve");
}

// ---- storage full --------------------------------------------------------------

// GIVEN rigd's storage directory on a 2 MiB tmpfs (rigd in its own mount
//       namespace: `unshare -rm`, so no root is needed and nothing leaks)
// WHEN a run fills it
// THEN the run aborts naming the storage, outcome.json says so, the table is
//      stopped, at most 1 s of sensor time before the abort is lost; once
//      space is freed the next run completes
TEST(FaultMatrix, StorageFull) {
  FaultRig rig("storage-full");
  const auto [urc, uout] = run({"/usr/bin/unshare", "-rm", "/bin/true"}, rig.dir, 10s);
  if (urc != 0) GTEST_SKIP() << "no user+mount namespace here (unshare -rm: " << uout << ")";
  fs::create_directories(rig.runs());
  rig.start_serving();
  rig.write_config();
  rig.rigd = std::make_unique<Process>(
      std::vector<std::string>{"/usr/bin/unshare", "-rm", "/bin/sh", "-c",
                               "mount -t tmpfs -o size=2m rigd-runs '" + rig.runs().string() +
                                   "' && exec '" + bin("rigd") + "' --config '" +
                                   rig.config().string() + "'"},
      rig.dir / "rigd.log");
  ASSERT_TRUE(rig.wait_ready()) << rig.rigd->output();
  // rigd's view of its storage: through its own mount namespace.
  const fs::path seen = fs::path("/proc/" + std::to_string(rig.rigd->pid()) + "/root");
  auto in_ns = [&](const fs::path& p) { return seen / p.relative_path(); };
  ASSERT_TRUE(rig.start_short(80, 80).value("ok", false));  // ~190 s: 2.6 MB
  const json end = rig.wait_end();
  ASSERT_FALSE(end.is_null());
  const fs::path dir = in_ns(rig.run_dir());
  const json oc = final_outcome(dir);
  ASSERT_TRUE(oc.is_object()) << "no outcome.json in " << dir << ": "
                              << run({"/bin/ls", "-la", dir.string()}, rig.dir).second
                              << rig.rigd->output();
  EXPECT_EQ(oc.value("state", ""), "aborted") << oc.dump(2) << rig.rigd->output();
  EXPECT_TRUE(contains(oc.value("reason", ""), "storage")) << oc.dump(2);
  // The fault: the write that failed, at the sensor time of its sample.
  const double fault_t = oc.value("storage_error_t_s", NAN);
  EXPECT_TRUE(std::isfinite(fault_t)) << oc.dump(2);
  if (oc.contains("abort_stop")) expect_stopped_after_abort(rig, oc, fault_t);
  const ImuRecord imu = read_imu_times(dir / "imu.csv", rig.imu_rate_hz);
  const double lost = std::max(0.0, fault_t - imu.last_t_s);
  EXPECT_LE(lost, 1.0) << "the write failed at " << fault_t << " s, imu.csv ends at "
                       << imu.last_t_s << " s";
  EXPECT_EQ(imu.disorder, 0u) << "imu.csv has rows written twice";
  EXPECT_FALSE(fs::exists(dir / ".outcome-reserve"));
  // The operator frees the space: the faulted run's imu.csv goes.
  fs::remove(dir / "imu.csv");
  rig.expect_recovery("storage full", outcome_text(oc), lost);
}

// ---- e-stop while the table link reconnects -----------------------------------

// GIVEN a run in a rotation, rigd on the emulator's GPIO lines, the
//       turntable link through a proxy
// WHEN the table link is cut, and while rigd reconnects the e-stop line is
//      pressed, then the link is restored
// THEN the run aborts naming the link, the e-stop's stop is recorded as
//      failed (nothing to send it on) and is sent once the link is back:
//      the table counts it and is at rest
TEST(FaultMatrix, EstopWhileTheTableLinkReconnects) {
  FaultRig rig("estop-reconnect");
  rig.gpio_port = free_port();
  rig.proxy_table = true;
  ASSERT_NO_FATAL_FAILURE(rig.up());
  double fault_t = NAN;
  ASSERT_NO_FATAL_FAILURE(run_into_rotation(rig, fault_t));
  rig.table_link->cut();
  ASSERT_FALSE(rig.wait_end().is_null());
  ASSERT_TRUE(rig.wait_ready_is(false, 10s));
  const json before = rig.table_view();
  auto [rc, out] = rig.rigsim_gpio({"--estop", "on"});
  ASSERT_EQ(rc, 0) << out;
  std::this_thread::sleep_for(500ms);
  rig.table_link->restore();
  ASSERT_TRUE(rig.wait_ready_is(true, 20s)) << rig.rigd->output();
  // `ready` comes with the link; the stop owed goes out right after it.
  json view = rig.table_view();
  for (int i = 0; i < 500 && view.value("stops_commanded", 0) <= before.value("stops_commanded", 0);
       ++i) {
    std::this_thread::sleep_for(10ms);
    view = rig.table_view();
  }
  EXPECT_GT(view.value("stops_commanded", 0), before.value("stops_commanded", 0))
      << "the e-stop's stop never reached the table: " << view.dump();
  EXPECT_TRUE(axes_at_rest(view)) << view.dump();
  json oc = rig.outcome();
  for (int i = 0; i < 250 && !oc.contains("safety"); ++i) {
    std::this_thread::sleep_for(20ms);
    oc = json::parse(slurp(rig.run_dir() / "outcome.json"), nullptr, false);
  }
  EXPECT_EQ(oc.value("state", ""), "aborted") << oc.dump(2);
  EXPECT_TRUE(contains(oc.value("reason", ""), "turntable: link lost")) << oc.dump(2);
  ASSERT_TRUE(oc.contains("safety")) << oc.dump(2) << rig.rigd->output();
  EXPECT_EQ(oc["safety"].value("trip", ""), "estop");
  EXPECT_FALSE(oc["safety"].value("stop_acked", true)) << oc.dump(2);
  const double lost = lost_at_end(rig.imu(), oc, fault_t);
  std::tie(rc, out) = rig.rigsim_gpio({"--estop", "off"});
  ASSERT_EQ(rc, 0) << out;
  rig.expect_recovery("e-stop during the table's reconnect", outcome_text(oc), lost);
}

}  // namespace
}  // namespace rig::fault::test
