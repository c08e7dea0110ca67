// The control socket's hardening (issue 12) against a running rigd with no
// rig behind it: precise JSON errors, the Unix socket's mode from its
// creation, a cap per listener, the auth handshake and idle timeouts, the
// wrong-token back-off (one log line per burst), private token files.
#include <linux/filter.h>
#include <linux/seccomp.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/syscall.h>

#include <cstddef>

#include "control_test_util.h"

namespace rig::daemon::test {
namespace {

constexpr const char* kToken = "s3cret-token-123";

size_t count_of(const std::string& hay, const std::string& needle) {
  size_t n = 0;
  for (auto p = hay.find(needle); p != std::string::npos; p = hay.find(needle, p + 1)) ++n;
  return n;
}

class Control : public ::testing::Test {
 protected:
  void SetUp() override {
    rig = std::make_unique<RigFixture>("ctl");
    tcp_port = free_port();
    write_private(rig->dir / "token", std::string(kToken) + "\n");
    rig->control_extra = "tcp = \"127.0.0.1:" + std::to_string(tcp_port) + "\"\ntoken_file = \"" +
                         (rig->dir / "token").string() +
                         "\"\ninsecure = true\nidle_timeout_s = 2\n";
    rig->start_rigd();  // no emulator: the rig stays unreachable
    ASSERT_TRUE(listeners_up(*rig, tcp_port)) << rig->rigd->output();
  }
  LineClient authed_tcp() {
    auto c = LineClient::tcp(tcp_port);
    c.read();
    const json r = c.request({{"cmd", "auth"}, {"token", kToken}});
    EXPECT_EQ(r["ok"], true) << r;
    return c;
  }
  std::unique_ptr<RigFixture> rig;
  int tcp_port = 0;
};

// GIVEN requests with invalid UTF-8 and a number beyond a double
// WHEN sent on the socket
// THEN each gets bad_request saying which (not "not a JSON object"), and
//      the session goes on
TEST_F(Control, InvalidUtf8AndHugeNumbersGetPreciseMessages) {
  auto c = LineClient::unix_socket(rig->socket());
  c.read();
  c.send_raw("{\"cmd\":\"stat\xff\xfe\"}\n");
  json r = c.read();
  EXPECT_EQ(r["error"], "bad_request");
  EXPECT_NE(r.value("message", "").find("invalid UTF-8 at byte"), std::string::npos) << r;
  c.send_raw("{\"cmd\":\"status\",\"id\":1e400}\n");
  r = c.read();
  EXPECT_EQ(r["error"], "bad_request");
  EXPECT_NE(r.value("message", "").find("out of range"), std::string::npos) << r;
  c.send_raw("{\"cmd\":\n");
  r = c.read();
  EXPECT_NE(r.value("message", "").find("invalid JSON at byte"), std::string::npos) << r;
  EXPECT_EQ(c.request({{"cmd", "status"}})["ok"], true);
}

// GIVEN 100 TCP connections that never authenticate
// WHEN a Unix-socket client asks for status and rigctl aborts
// THEN both are answered (the TCP pending cap of 64 refuses the rest with
//      busy), and the silent connections are closed 2 s after their banner
TEST_F(Control, SilentTcpConnectionsNeverLockOutTheUnixSocket) {
  std::vector<LineClient> idle;
  int busy = 0;
  for (int i = 0; i < 100; ++i) {
    idle.push_back(LineClient::tcp(tcp_port));
    ASSERT_TRUE(idle.back().ok());
  }
  for (auto& c : idle) {
    const json first = c.read();
    if (first.is_object() && first.value("error", "") == "busy") ++busy;
  }
  EXPECT_EQ(busy, 100 - 64);
  const json s = rig->request({{"cmd", "status"}});
  EXPECT_EQ(s["ok"], true) << s;
  auto [rc, out] = rig->rigctl({"abort"}, 10s);
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("no run is being recorded"), std::string::npos) << out;
  // Not authenticated within 2 s: told so and closed.
  const json last = idle.front().read();
  EXPECT_EQ(last.value("error", ""), "auth_timeout") << last;
  EXPECT_TRUE(idle.front().read().is_null());
  std::printf(
      "control: %zu idle TCP connections (%d refused busy); Unix status and rigctl abort "
      "answered\n",
      idle.size(), busy);
}

// GIVEN 32 authenticated TCP sessions (the TCP cap)
// WHEN a 33rd authenticates
// THEN it gets busy; the Unix socket still answers
TEST_F(Control, AuthenticatedTcpSessionsHaveTheirOwnCap) {
  std::vector<LineClient> sessions;
  for (int i = 0; i < 32; ++i) sessions.push_back(authed_tcp());
  auto extra = LineClient::tcp(tcp_port);
  extra.read();
  const json r = extra.request({{"cmd", "auth"}, {"token", kToken}});
  EXPECT_EQ(r.value("error", ""), "busy") << r;
  EXPECT_EQ(rig->request({{"cmd", "status"}})["ok"], true);
  // A token in the request itself (the old way) authenticates as well.
  sessions.pop_back();
  std::this_thread::sleep_for(50ms);
  auto old_style = LineClient::tcp(tcp_port);
  old_style.read();
  EXPECT_EQ(old_style.request({{"cmd", "status"}, {"token", kToken}})["ok"], true);
}

// GIVEN idle_timeout_s = 2
// WHEN an authenticated TCP session and a Unix session stay silent
// THEN each is told idle_timeout and closed; a session that keeps asking is not
TEST_F(Control, IdleSessionsAreClosed) {
  auto t = authed_tcp();
  auto u = LineClient::unix_socket(rig->socket());
  u.read();
  auto busy = LineClient::unix_socket(rig->socket());
  busy.read();
  for (int i = 0; i < 6; ++i) {
    std::this_thread::sleep_for(500ms);
    EXPECT_EQ(busy.request({{"cmd", "status"}})["ok"], true) << "at " << i;
  }
  EXPECT_EQ(t.read().value("error", ""), "idle_timeout");
  EXPECT_TRUE(t.read().is_null());
  EXPECT_EQ(u.read().value("error", ""), "idle_timeout");
  EXPECT_TRUE(u.read().is_null());
}

// GIVEN one peer trying wrong tokens as fast as it can for 3 s
// WHEN rigd answers
// THEN each wrong token is answered after a growing delay (0.5 s, 1 s,
//      2 s ...) and the connection closed: a few tries, not thousands; one
//      log line for the burst; the right token from the same address still
//      works at once
TEST_F(Control, WrongTokensBackOffPerPeerAndLogOncePerBurst) {
  const auto t0 = std::chrono::steady_clock::now();
  int tries = 0;
  while (std::chrono::steady_clock::now() - t0 < 3s) {
    auto c = LineClient::tcp(tcp_port);
    c.read();
    const json r = c.request({{"cmd", "auth"}, {"token", "guess-" + std::to_string(tries)}});
    ASSERT_EQ(r.value("error", ""), "unauthorized") << r;
    EXPECT_TRUE(c.read().is_null());  // closed after the reply
    ++tries;
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("control: %d wrong tokens in %.1f s (%.2f tries/s)\n", tries, s, tries / s);
  EXPECT_LE(tries, 4);
  const auto a0 = std::chrono::steady_clock::now();
  auto ok = authed_tcp();
  const double auth_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - a0).count();
  EXPECT_LT(auth_s, 0.4) << "the right token waited for the back-off";
  EXPECT_EQ(ok.request({{"cmd", "status"}})["ok"], true);
  const std::string log = rig->rigd->output();
  EXPECT_EQ(count_of(log, "wrong token from 127.0.0.1"), 1u) << log;
}

// GIVEN a token file others may read
// WHEN rigd checks its configuration
// THEN it refuses (exit 2) naming the file and the fix
TEST(ControlConfig, ATokenFileOthersMayReadIsRefused) {
  const fs::path dir = make_temp_dir("ctl-token");
  std::ofstream(dir / "token") << kToken << "\n";
  fs::permissions(dir / "token", fs::perms::owner_read | fs::perms::owner_write |
                                     fs::perms::group_read | fs::perms::others_read);
  std::ofstream(dir / "rigd.toml") << "[control]\nunix = \"" << (dir / "s").string()
                                   << "\"\ntcp = \"127.0.0.1:7700\"\ninsecure = true\n"
                                   << "token_file = \"" << (dir / "token").string() << "\"\n";
  auto [rc, out] = run({bin("rigd"), "--config", (dir / "rigd.toml").string(), "--check"}, dir);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("chmod 600 " + (dir / "token").string()), std::string::npos) << out;
  EXPECT_NE(out.find("mode 0644"), std::string::npos) << out;
  // rigctl refuses it as well, before connecting.
  std::tie(rc, out) = run(
      {bin("rigctl"), "--tcp", "127.0.0.1:1", "--token-file", (dir / "token").string(), "status"},
      dir);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("chmod 600"), std::string::npos) << out;
  fs::permissions(dir / "token", fs::perms::owner_read | fs::perms::owner_write);
  std::tie(rc, out) = run({bin("rigd"), "--config", (dir / "rigd.toml").string(), "--check"}, dir);
  EXPECT_EQ(rc, 0) << out;
  fs::remove_all(dir);
}

// GIVEN rigd.toml with [calibration] methods = ["kalman", "systematic"],
//       terms = "core+Ka2", then with method = "kalman", terms = "core+tGA"
// WHEN rigd checks it
// THEN the first is valid and --check names the estimators and the term
//      set; the second exits 2 naming the file, line and key and the reason
TEST(ControlConfig, CheckNamesTheCalibrationMethodAndRefusesTgaForTheSlopeMethod) {
  const fs::path dir = make_temp_dir("ctl-calibration");
  const std::string control = "[control]\nunix = \"" + (dir / "s").string() + "\"\n";
  std::ofstream(dir / "rigd.toml")
      << control << "[calibration]\nmethods = [\"kalman\", \"systematic\"]\nterms = \"core+Ka2\"\n";
  auto [rc, out] = run({bin("rigd"), "--config", (dir / "rigd.toml").string(), "--check"}, dir);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("end-of-run calibration kalman, systematic, terms core+Ka2"),
            std::string::npos)
      << out;
  std::ofstream(dir / "rigd.toml")
      << control << "[calibration]\nmethod = \"kalman\"\nterms = \"core+Ka2+lever+tGA\"\n";
  std::tie(rc, out) = run({bin("rigd"), "--config", (dir / "rigd.toml").string(), "--check"}, dir);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("end-of-run calibration kalman, terms core+Ka2+lever+tGA"), std::string::npos)
      << out;
  std::ofstream(dir / "rigd.toml")
      << control << "[calibration]\nmethods = [\"kalman\", \"systematic\"]\nterms = \"core+tGA\"\n";
  std::tie(rc, out) = run({bin("rigd"), "--config", (dir / "rigd.toml").string(), "--check"}, dir);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("rigd.toml:5: [calibration] terms = \"core+tGA\": the end-of-run slope "
                     "method cannot observe lever or tGA"),
            std::string::npos)
      << out;
  fs::remove_all(dir);
}

/// Makes chmod, fchmod and fchmodat fail with EPERM in this process and
/// what it executes (seccomp), so only a mode set at creation remains.
bool forbid_chmod() {
  sock_filter f[] = {
      BPF_STMT(BPF_LD | BPF_W | BPF_ABS, offsetof(seccomp_data, nr)),
      BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, SYS_chmod, 4, 0),
      BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, SYS_fchmod, 3, 0),
      BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, SYS_fchmodat, 2, 0),
      BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, 452 /* fchmodat2 */, 1, 0),
      BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_ALLOW),
      BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_ERRNO | EPERM),
  };
  sock_fprog prog{static_cast<unsigned short>(sizeof f / sizeof f[0]), f};
  return ::prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) == 0 &&
         ::prctl(PR_SET_SECCOMP, SECCOMP_MODE_FILTER, &prog) == 0;
}

// GIVEN rigd started with umask 0 and chmod forbidden (seccomp)
// WHEN it creates its Unix socket
// THEN the socket is 0660 all the same: the mode is set as bind creates
//      the file, so there is no moment where others may connect
TEST(ControlSocket, TheUnixSocketIsCreatedWithItsMode) {
  const fs::path dir = make_temp_dir("ctl-mode");
  const fs::path sock = dir / "rigd.sock";
  std::ofstream(dir / "rigd.toml")
      << "[control]\nunix = \"" << sock.string() << "\"\n"
      << "[storage]\ndir = \"" << (dir / "runs").string() << "\"\n"
      << "[rig]\nturntable = \"modbus-tcp:127.0.0.1:" << free_port() << "\"\n";
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::umask(0);
    if (!forbid_chmod()) ::_exit(77);
    const int fd = ::open((dir / "rigd.log").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    const std::string b = bin("rigd"), c = (dir / "rigd.toml").string();
    ::execl(b.c_str(), b.c_str(), "--config", c.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  for (int i = 0; i < 500 && !fs::exists(sock); ++i) std::this_thread::sleep_for(10ms);
  struct stat st {};
  const int r = ::stat(sock.c_str(), &st);
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (WIFEXITED(status) && WEXITSTATUS(status) == 77) GTEST_SKIP() << "no seccomp here";
  ASSERT_EQ(r, 0) << slurp(dir / "rigd.log");
  EXPECT_EQ(st.st_mode & 0777, 0660u) << slurp(dir / "rigd.log");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace rig::daemon::test
