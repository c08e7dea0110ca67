// Plans come only from the plan directory ([plan] dir), by name, capped in
// size and read off the event loop (issue 12, finding 1): against the
// emulated rig (`rigsim serve` + rigd, a few seconds).
#include <sys/stat.h>

#include "daemon_test_util.h"
#include "rig/daemon/plan_store.h"
#include "rig/proto/run_format.h"

namespace rig::daemon::test {
namespace {

const char* const kSmallPlan =
    "name = \"one turn\"\n[[position]]\nouter_deg = 0\nmiddle_deg = 0\ninner_deg = 0\n"
    "  [[position.rotation]]\n  axis = \"outer\"\n  angle_deg = 90\n";

class PlanDir : public ::testing::Test {
 protected:
  void SetUp() override {
    rig = std::make_unique<RigFixture>("plans");
    plans = rig->dir / "plans";
    fs::create_directories(plans);
    rig->plan_extra = "dir = \"" + plans.string() + "\"\n";
    rig->control_extra = "idle_timeout_s = 1\n";
    rig->start_emulator();
    rig->start_rigd();
    ASSERT_TRUE(rig->wait_ready()) << rig->rigd->output();
  }
  void TearDown() override {
    if (rig && rig->rigd) rig->rigctl({"abort"}, 10s);
  }
  /// Sends start with `plan` on one connection and, before its reply,
  /// status on another; returns the start reply. The status must be
  /// answered whatever the plan read does.
  json start_while_asking_status(const std::string& plan) {
    auto c = LineClient::unix_socket(rig->socket());
    c.read();
    c.send_raw(json({{"cmd", "start"}, {"options", {{"plan", plan}}}}).dump() + "\n");
    const json s = rig->request({{"cmd", "status"}});
    EXPECT_EQ(s.value("ok", false), true)
        << "status not answered while plan " << plan << " was read";
    return c.read();
  }
  std::unique_ptr<RigFixture> rig;
  fs::path plans;
};

// GIVEN plan names that are paths, devices, FIFOs, symlinks out of the
//       plan directory, an oversized file and a file of secrets elsewhere
// WHEN a client starts a run with each
// THEN each is refused as bad_plan naming the plan, status is answered
//      meanwhile, no other file's content is echoed, and no run starts
TEST_F(PlanDir, NamesThatAreNotPlansInTheDirectoryAreRefused) {
  std::ofstream(rig->dir / "secret.toml") << "root_password = \"hunter2\"\n";
  fs::create_symlink(rig->dir / "secret.toml", plans / "leak.toml");
  ASSERT_EQ(::mkfifo((plans / "fifo.toml").c_str(), 0600), 0);
  {
    std::ofstream big(plans / "big.toml");
    for (int i = 0; i < 120000; ++i) big << "# padding line\n";
  }
  struct Case {
    std::string plan, expect;
  };
  const std::vector<Case> cases = {
      {"/dev/zero", "not a file name"},
      {(plans / "fifo.toml").string(), "not a file name"},
      {(rig->dir / "secret.toml").string(), "not a file name"},
      {"../secret", "contains \"..\""},
      {".hidden", "starts with '.'"},
      {"sub/x", "not a file name"},
      {"fifo", "is not a regular file"},
      {"leak", "is a symbolic link"},
      {"big", "limited to 1048576 bytes"},
      {"missing", "no file missing.toml in the plan directory"},
  };
  for (const auto& k : cases) {
    const json r = start_while_asking_status(k.plan);
    EXPECT_EQ(r.value("error", ""), "bad_plan") << k.plan << ": " << r;
    const std::string m = r.value("message", "");
    EXPECT_NE(m.find("plan \"" + k.plan + "\""), std::string::npos) << m;
    EXPECT_NE(m.find(k.expect), std::string::npos) << k.plan << ": " << m;
    EXPECT_EQ(m.find("root_password"), std::string::npos) << m;
    EXPECT_EQ(m.find("hunter2"), std::string::npos) << m;
  }
  const json s = rig->request({{"cmd", "status"}});
  EXPECT_TRUE(s["run"].is_null()) << s;
}

// GIVEN a plan file in the plan directory with a wrong key type
// WHEN started
// THEN the message names that plan, its line and key
TEST_F(PlanDir, ParseErrorsNameTheLineAndKeyOfThatPlan) {
  std::ofstream(plans / "bad.toml")
      << "name = \"bad\"\n[[position]]\nouter_deg = \"x\"\n  [[position.rotation]]\n"
      << "  angle_deg = 90\n";
  const json r = start_while_asking_status("bad");
  EXPECT_EQ(r.value("error", ""), "bad_plan") << r;
  const std::string m = r.value("message", "");
  EXPECT_NE(m.find("plan \"bad\":3"), std::string::npos) << m;
  EXPECT_NE(m.find("outer_deg"), std::string::npos) << m;
}

// GIVEN a valid plan in the plan directory, padded to near the 1 MiB cap
// WHEN rigctl starts it by name and a client watches the run with
//      idle_timeout_s = 1
// THEN the run starts with the plan's step count, status is answered while
//      the plan is read, and the watch session keeps receiving events for
//      3 s (a session with events flowing is not idle)
TEST_F(PlanDir, APlanByNameRunsAndAWatchIsNotIdle) {
  {
    std::ofstream p(plans / "near-cap.toml");
    p << kSmallPlan;
    while (p.tellp() < static_cast<std::streamoff>(kMaxPlanBytes - 100)) p << "# padding\n";
  }
  const json direct = start_while_asking_status("near-cap");
  ASSERT_EQ(direct.value("ok", false), true) << direct;
  EXPECT_EQ(direct.value("steps", 0), 1);
  rig->rigctl({"abort"}, 10s);
  ASSERT_TRUE(rig->wait_run([](const json& r) { return r.value("phase", "") == "done"; }, 30s));
  std::ofstream(plans / "small.toml") << kSmallPlan;
  auto [rc, out] = rig->rigctl({"start", "--plan", "small"}, 20s);
  ASSERT_EQ(rc, 0) << out << rig->rigd->output();
  EXPECT_NE(out.find("(1 steps)"), std::string::npos) << out;
  auto w = LineClient::unix_socket(rig->socket());
  w.read();
  EXPECT_EQ(w.request({{"cmd", "watch"}})["ok"], true);
  const auto t0 = std::chrono::steady_clock::now();
  int events = 0;
  while (std::chrono::steady_clock::now() - t0 < 3s) {
    const json ev = w.read();
    ASSERT_TRUE(ev.is_object()) << "watch closed after " << events << " events";
    ASSERT_NE(ev.value("error", ""), "idle_timeout");
    if (ev.value("event", "") == "end") break;
    ++events;
  }
  EXPECT_GT(events, 5);
}

// GIVEN a plan file with its own timing (rate 10 deg/s, dwell 6 s; position
//       1: a 20 s static window, align 3 s, a rotation with dwell 4 s and
//       one with the plan's; position 2: a 20 s static window only) and rigd's [plan] align_s =
//       dwell_s = 20, rate_dps = 1
// WHEN a client starts it against the emulator and polls status
// THEN the plan's values win (rigd-run.json, steps.csv windows), status
//      shows phase "static" with eta_s counting the static windows still to
//      come, the run completes, and static.csv holds both windows, the
//      first ending where step 1's alignment starts, the last after the last
//      dwell; the recording reads back whole
TEST_F(PlanDir, APlansOwnWindowsAndStaticWindowsRunAsWritten) {
  std::ofstream(plans / "timed.toml") << R"(name = "timed"
rate_dps = 10
dwell_s = 6
[[position]]
outer_deg = 0
middle_deg = 0
inner_deg = 0
static_s = 20
align_s = 3
  [[position.rotation]]
  angle_deg = 90
  dwell_s = 4
  [[position.rotation]]
  angle_deg = 90
[[position]]
static_s = 20
)";
  const json r = rig->request({{"cmd", "start"}, {"options", {{"plan", "timed"}}}});
  ASSERT_EQ(r.value("ok", false), true) << r;
  EXPECT_EQ(r.value("steps", 0), 2);
  const fs::path dir = r.value("dir", "");
  double eta_first_static = -1, eta_last_static = -1;
  ASSERT_TRUE(rig->wait_run(
      [&](const json& run) {
        if (run.value("phase", "") == "static") {
          const double eta = run.value("eta_s", -1.0);
          if (run.value("steps_done", -1) == 0 && eta_first_static < 0) eta_first_static = eta;
          if (run.value("steps_done", -1) == 2) eta_last_static = std::max(eta_last_static, eta);
        }
        return run.value("phase", "") == "done";
      },
      60s))
      << rig->rigd->output();
  // Position 1's static window: the rest of it, 3 s align, two rotations
  // (9 s + 1 s accel + 1 s settle each) and their 4 s and 6 s dwells, the
  // move and settle to position 2 and its 20 s static window.
  EXPECT_GT(eta_first_static, 20 + 3 + 4 + 6 + 2 * 9.0) << eta_first_static;
  // The last static window and nothing after it (the first status in it).
  EXPECT_GT(eta_last_static, 0.0);
  EXPECT_LE(eta_last_static, 20.0 + 0.5);
  const json oc = final_outcome(dir);
  EXPECT_EQ(oc.value("state", ""), "completed") << oc;
  const json meta = json::parse(slurp(dir / "rigd-run.json"));
  EXPECT_DOUBLE_EQ(meta["plan"].value("dwell_s", 0.0), 6.0);
  EXPECT_DOUBLE_EQ(meta["plan"].value("rate_dps", 0.0), 10.0);
  const rig::Run run = rig::read_run(dir);
  ASSERT_EQ(run.steps.size(), 2u);
  const auto& st = run.steps;
  // A window ends at the first control cycle after its length (a few ms
  // of wall time, under a second of sensor time at the emulator's 100x);
  // a dwell's end is its planned one.
  auto expect_window = [](double len_s, double asked_s, const char* what) {
    EXPECT_GE(len_s, asked_s - 0.011) << what;
    EXPECT_LT(len_s, asked_s + 2.0) << what;
  };
  expect_window(st[0].rotate_start_s - st[0].align_start_s, 3.0, "align");
  EXPECT_NEAR(st[0].dwell_end_s - st[0].rotate_end_s, 4.0, 1e-9);
  EXPECT_NEAR(st[1].dwell_end_s - st[1].rotate_end_s, 6.0, 1e-9);
  ASSERT_EQ(run.static_windows.size(), 2u);
  const auto& sw = run.static_windows;
  expect_window(sw[0].end_s - sw[0].start_s, 20.0, "static 1");
  EXPECT_EQ(sw[0].end_s, st[0].align_start_s);
  expect_window(sw[1].end_s - sw[1].start_s, 20.0, "static 2");
  EXPECT_GE(sw[1].start_s, st[1].dwell_end_s);
}

}  // namespace
}  // namespace rig::daemon::test
