// The fault matrix's rig: the emulator (`rigsim serve` with --status-out,
// so a test sees what rigd commanded) and rigd on loopback, optionally with
// a LinkProxy on the turntable, IMU and GPIO links; a short plan; and the
// checks every cell makes: the table's view, the data recorded, the run's
// outcome, and the recovery (status answers, the next run completes).
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "../daemon/daemon_test_util.h"
#include "link_proxy.h"

namespace rig::fault::test {

using namespace rig::daemon::test;

/// imu.csv's timestamps: the last complete row and the sensor time missing
/// inside the recording (gaps longer than 1.5 sample periods).
struct ImuRecord {
  size_t rows = 0;
  double first_t_s = NAN, last_t_s = NAN;
  double missing_s = 0;
  size_t disorder = 0;  ///< rows not after the one before (a row written twice)
};

inline ImuRecord read_imu_times(const fs::path& csv, double rate_hz) {
  ImuRecord r;
  const std::string text = slurp(csv);
  size_t pos = text.find('\n');  // after the header
  double prev = NAN;
  while (pos != std::string::npos && pos + 1 < text.size()) {
    const size_t end = text.find('\n', pos + 1);
    if (end == std::string::npos) break;  // the last row is incomplete (a kill, a full disk)
    const std::string line = text.substr(pos + 1, end - pos - 1);
    pos = end;
    char* stop = nullptr;
    const double t = std::strtod(line.c_str(), &stop);
    if (stop == line.c_str() || *stop != ',') continue;
    if (!std::isnan(prev) && t - prev > 1.5 / rate_hz) r.missing_s += t - prev - 1.0 / rate_hz;
    if (!std::isnan(prev) && !(t > prev)) ++r.disorder;
    if (r.rows++ == 0) r.first_t_s = t;
    r.last_t_s = prev = t;
  }
  return r;
}

/// What the cells check the table against (the emulator's status file).
inline bool axes_at_rest(const json& view) {
  if (!view.is_object()) return false;
  for (const auto& a : view["axes"])
    if (a.value("moving", true) || std::abs(a.value("rate_dps", 1.0)) > 1e-9) return false;
  return true;
}

struct FaultRig : RigFixture {
  bool proxy_table = false, proxy_imu = false, proxy_gpio = false;
  std::unique_ptr<LinkProxy> table_link, imu_link, gpio_link;
  std::string run_id;  ///< the faulted run
  const std::chrono::steady_clock::time_point wall0 = std::chrono::steady_clock::now();

  explicit FaultRig(const std::string& tag) : RigFixture("fault-" + tag) {
    plan_extra = "dir = \"" + dir.string() + "\"\n";
    // As the HIL tests: rigd and the emulator under ASan on a loaded 2-core
    // host see scheduling gaps of 0.5 s; the stalls below are longer.
    rig_extra = "imu_timeout_s = 2\n";
    std::ofstream(dir / "short.toml")
        << "name = \"fault matrix\"\n[[position]]\nouter_deg = 0\nmiddle_deg = 0\ninner_deg = 0\n"
        << "  [[position.rotation]]\n  axis = \"outer\"\n  angle_deg = 90\n"
        << "  [[position.rotation]]\n  axis = \"inner\"\n  angle_deg = 90\n";
  }
  fs::path table_status() const { return dir / "table-status.json"; }

  /// Proxies as asked, the emulator, rigd; waits for ready.
  void up() {
    if (proxy_table) {
      table_link = std::make_unique<LinkProxy>(modbus_port, '\0');
      modbus_via = table_link->port();
    }
    if (proxy_imu) {
      imu_link = std::make_unique<LinkProxy>(can_port, '>');
      can_via = imu_link->port();
    }
    if (proxy_gpio) {
      if (gpio_port == 0) gpio_port = free_port();
      gpio_link = std::make_unique<LinkProxy>(gpio_port, '\n');
      gpio_via = gpio_link->port();
    }
    start_serving();
    start_rigd();
    ASSERT_TRUE(wait_ready()) << rigd->output() << emulator->output();
  }
  void start_serving() { start_emulator({"--status-out", table_status().string()}); }

  /// The emulator (table, IMU, GPIO) freezes for `d` (SIGSTOP, SIGCONT).
  void stall_emulator(std::chrono::milliseconds d) {
    emulator->signal(SIGSTOP);
    std::this_thread::sleep_for(d);
    emulator->signal(SIGCONT);
  }
  /// The emulator's newest view of the table (null if none yet).
  json table_view() const {
    for (int i = 0; i < 100; ++i) {
      const json j = json::parse(slurp(table_status()), nullptr, false);
      if (j.is_object()) return j;
      std::this_thread::sleep_for(10ms);
    }
    return nullptr;
  }
  /// The view once its simulated time is past t_s (null after 10 s wall).
  json table_view_after(double t_s) const {
    for (int i = 0; i < 1000; ++i) {
      const json j = table_view();
      if (j.is_object() && j.value("t_s", 0.0) > t_s) return j;
      std::this_thread::sleep_for(10ms);
    }
    return nullptr;
  }

  /// After a freeze the emulator sends the IMU samples it owes as fast as it
  /// can, while its table keeps to the wall clock: until it has caught up,
  /// rigd's sensor time runs ahead of the table, and a run started then
  /// times out (in sensor time) before the table has moved. No real IMU
  /// does that. Waits until rigd's IMU time is within 10 s (0.1 s wall at
  /// time scale 100) of the emulator's table time.
  bool wait_imu_caught_up(std::chrono::milliseconds timeout = 20s) {
    return wait_status(
        [&](const json& st) {
          const json imu_t = st.value("rig", json::object())
                                 .value("imu", json::object())
                                 .value("sensor_time_s", json(nullptr));
          const json view = table_view();
          return imu_t.is_number() && view.is_object() &&
                 view.value("t_s", 0.0) - imu_t.get<double>() < 10.0;
        },
        timeout);
  }
  /// Starts the short plan (2 rotations at 10 deg/s); returns the reply.
  json start_short(double align_s, double dwell_s) {
    const json r = request({{"cmd", "start"},
                            {"options",
                             {{"plan", "short"},
                              {"align_s", align_s},
                              {"dwell_s", dwell_s},
                              {"rate_dps", 10},
                              {"label", "fault matrix"}}}});
    if (r.value("ok", false)) run_id = r.value("run", "");
    return r;
  }
  /// The run's status once `phase` is reached (null on timeout or end).
  json wait_phase(const std::string& phase, std::chrono::milliseconds timeout = 30s) {
    json st;
    const bool ok = wait_run(
        [&](const json& r) {
          st = r;
          return r.value("phase", "") == phase || r.value("state", "") != "running";
        },
        timeout);
    return ok && st.value("phase", "") == phase ? st : json(nullptr);
  }
  /// The run's status once it has ended (null on timeout).
  json wait_end(std::chrono::milliseconds timeout = 60s) {
    json st;
    const bool ok = wait_run(
        [&](const json& r) {
          st = r;
          return r.value("state", "") != "running";
        },
        timeout);
    return ok ? st : json(nullptr);
  }
  fs::path run_dir() const { return runs() / run_id; }
  /// The run's final outcome.json (after the end-of-run solve).
  json outcome() const { return final_outcome(run_dir()); }
  ImuRecord imu() const { return read_imu_times(run_dir() / "imu.csv", imu_rate_hz); }

  /// SIGTERM to rigd and the emulator: both exit 0, and no log of either
  /// (under ASan+UBSan) holds a sanitizer report.
  void expect_clean_exits() {
    for (Process* p : {rigd.get(), emulator.get()}) {
      if (!p || !p->running()) continue;
      p->signal(SIGTERM);
      const auto rc = p->wait(20s);
      EXPECT_EQ(rc.value_or(-1), 0) << p->output();
    }
    for (const char* log : {"rigd.log", "rigd2.log", "emulator.log"}) {
      const std::string text = slurp(dir / log);
      for (const char* report : {"AddressSanitizer", "LeakSanitizer", "runtime error:"})
        EXPECT_EQ(text.find(report), std::string::npos) << log << ":\n" << text;
    }
  }
  /// rigd answers status, gets ready, and a short run completes. Prints the
  /// cell's row of the matrix table.
  void expect_recovery(const std::string& cell, const std::string& outcome_text, double lost_s) {
    const json st = request({{"cmd", "status"}});
    const bool status_ok = st.value("ok", false);
    EXPECT_TRUE(status_ok) << st.dump();
    const bool ready = wait_ready(30s);
    EXPECT_TRUE(ready) << request({{"cmd", "status"}}).dump() << rigd->output();
    bool next_ok = false;
    if (ready) {
      EXPECT_TRUE(wait_imu_caught_up()) << request({{"cmd", "status"}}).dump();
      const std::string faulted = run_id;
      const json r = start_short(3, 3);
      EXPECT_TRUE(r.value("ok", false)) << r.dump();
      const json end = wait_end();
      next_ok = end.value("state", "") == "completed";
      EXPECT_TRUE(next_ok) << end.dump() << "\nthe table: " << table_view().dump() << "\n"
                           << rigd->output();
      run_id = faulted;
    }
    expect_clean_exits();
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    std::printf("FAULT MATRIX | %s | %s | %.3f | status %s, next run %s | %.1f s\n", cell.c_str(),
                outcome_text.c_str(), lost_s, status_ok ? "ok" : "FAILED",
                next_ok ? "ok" : "FAILED", wall);
  }
};

}  // namespace rig::fault::test
