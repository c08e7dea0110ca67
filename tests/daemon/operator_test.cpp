// What an operator sees around a restart of rigd and at the control socket
// (issue 18, finding 7): the last run from the storage directory in
// status, watch and STATUS=, result's note when the newest run has no
// calibration, the modes of what rigd writes, and the group to join when
// the socket refuses.
#include <grp.h>
#include <sys/stat.h>

#include <regex>

#include "daemon_test_util.h"

namespace rig::daemon::test {
namespace {

void write_file(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

/// A run directory as rigd leaves it: `steps` rows in steps.csv of 16.
void plant_run(const fs::path& runs, const std::string& id, int steps, const std::string& state,
               const std::string& reason, bool calibration) {
  const fs::path d = runs / id;
  write_file(d / "rigd-run.json", json({{"id", id}, {"steps_total", 16}}).dump());
  std::string csv = "step,t_align_start_s\n";
  for (int i = 0; i < steps; ++i) csv += std::to_string(i + 1) + ",0\n";
  write_file(d / "steps.csv", csv);
  write_file(d / "outcome.json", json({{"state", state}, {"reason", reason}}).dump());
  if (calibration) {
    write_file(d / "calibration.json", json({{"method", "systematic"}}).dump());
    write_file(d / "report.txt", "report of " + id + "\n");
  }
}

// GIVEN a storage directory with a calibrated run and, newer, a run aborted
//       after 7 of 16 steps, recorded by an earlier rigd
// WHEN rigd (re)starts on the emulated rig
// THEN rigctl status names the aborted run as the last (before: "no run
//      since rigd started") and the memory with one decimal; STATUS= keeps
//      its outcome; watch says it has ended and exits 3 (before: refused);
//      result shows the calibrated run and says the newest has none
TEST(Operator, AfterARestartTheLastRunIsReported) {
  RigFixture rig("operator-restart");
  plant_run(rig.runs(), "20260101T000000Z", 16, "completed", "", true);
  plant_run(rig.runs(), "20260102T000000Z", 7, "aborted", "requested", false);
  const int fd = bind_datagram_socket(rig.dir / "notify.sock");
  rig.start_emulator();
  rig.start_rigd({"NOTIFY_SOCKET=" + (rig.dir / "notify.sock").string()});
  ASSERT_TRUE(rig.wait_ready()) << rig.rigd->output();

  auto [rc, out] = rig.rigctl({"status"});
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("last run 20260102T000000Z aborted: requested (7/16 steps), recorded "
                     "before rigd started"),
            std::string::npos)
      << out;
  EXPECT_TRUE(std::regex_search(out, std::regex("resident [0-9]+\\.[0-9] MB\n"))) << out;

  std::string status;
  const auto end = std::chrono::steady_clock::now() + 10s;
  while (std::chrono::steady_clock::now() < end && status.find("idle") == std::string::npos) {
    char b[4096];
    const ssize_t n = ::recv(fd, b, sizeof b, 0);
    if (n > 0) status = std::string(b, static_cast<size_t>(n));
  }
  ::close(fd);
  EXPECT_EQ(status, "STATUS=idle; last run 20260102T000000Z: aborted (requested)");

  std::tie(rc, out) = rig.rigctl({"watch"});
  EXPECT_EQ(rc, 3) << out;
  EXPECT_NE(out.find("run 20260102T000000Z has already ended:\n"
                     "run 20260102T000000Z aborted: requested (7/16 steps)"),
            std::string::npos)
      << out;

  std::tie(rc, out) = rig.rigctl({"result"});
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("report of 20260101T000000Z"), std::string::npos) << out;
  EXPECT_NE(out.find("run 20260101T000000Z is the newest run with a calibration; the newest "
                     "run, 20260102T000000Z, is aborted: requested and has none"),
            std::string::npos)
      << out;
  std::tie(rc, out) = rig.rigctl({"result", "20260101T000000Z"});
  EXPECT_EQ(out.find("newest run"), std::string::npos) << out;
}

// GIVEN rigd started with umask 0
// WHEN a run records and is aborted
// THEN every directory rigd made is 0750 and every file 0640: group rigd
//      reads, only rigd writes or deletes (before: the umask decided, 0777/0666)
TEST(Operator, WhatRigdWritesIsGroupReadableNotWritable) {
  RigFixture rig("operator-modes");
  rig.start_emulator();
  rig.write_config();
  const mode_t old = ::umask(0);
  rig.start_rigd();
  ::umask(old);
  ASSERT_TRUE(rig.wait_ready()) << rig.rigd->output();
  const json r = rig.request({{"cmd", "start"}, {"options", {{"align_s", 3}, {"dwell_s", 3}}}});
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  ASSERT_TRUE(rig.wait_run([](const json& run) {
    return run.value("phase", "preflight") != "preflight";
  })) << rig.rigd->output();
  rig.request({{"cmd", "abort"}});
  ASSERT_TRUE(rig.wait_run([](const json& run) { return run.value("phase", "") == "done"; }))
      << rig.rigd->output();
  int dirs = 0, files = 0;
  EXPECT_EQ(fs::status(rig.runs()).permissions() & fs::perms::all,
            fs::perms(0750) & fs::perms::all);
  for (const auto& e : fs::recursive_directory_iterator(rig.runs())) {
    const auto mode = static_cast<unsigned>(e.symlink_status().permissions() & fs::perms::all);
    if (e.is_directory()) {
      ++dirs;
      EXPECT_EQ(mode, 0750u) << e.path();
    } else {
      ++files;
      EXPECT_EQ(mode, 0640u) << e.path();
    }
  }
  EXPECT_GE(dirs, 1);
  EXPECT_GE(files, 5);  // run.json, imu.csv, table.csv, steps.csv, outcome.json, ...
}

// GIVEN a control socket the user may not open
// WHEN rigctl connects (as nobody when the test runs as root)
// THEN it says to join group rigd (before: "Permission denied (is rigd running?)")
TEST(Operator, PermissionDeniedNamesTheGroupToJoin) {
  const fs::path dir = make_temp_dir("operator-perm");
  const fs::path sock = dir / "rigd.sock";
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, sock.c_str(), sizeof a.sun_path - 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ASSERT_EQ(::listen(fd, 1), 0);
  ::chmod(sock.c_str(), 0);
  const fs::path out = dir / "rigctl.out";
  const int ofd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0666);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(ofd, 1);
    ::dup2(ofd, 2);
    if (::geteuid() == 0) {  // root opens any socket: be nobody
      const gid_t g = 65534;
      if (::setgroups(1, &g) != 0 || ::setgid(65534) != 0 || ::setuid(65534) != 0) ::_exit(126);
    }
    const std::string rigctl = bin("rigctl");
    ::execl(rigctl.c_str(), rigctl.c_str(), "--socket", sock.c_str(), "status", nullptr);
    ::_exit(127);
  }
  ::close(ofd);
  int st = 0;
  ASSERT_EQ(::waitpid(pid, &st, 0), pid);
  ::close(fd);
  const std::string text = slurp(out);
  EXPECT_EQ(WEXITSTATUS(st), 1) << text;
  EXPECT_NE(text.find("Permission denied on " + sock.string() +
                      ": add yourself to group rigd (sudo usermod -aG rigd $USER, then log in "
                      "again)"),
            std::string::npos)
      << text;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace rig::daemon::test
