// Helpers for the daemon's process-level tests: a temp dir, free loopback
// ports, child processes with captured output and bounded waits, and a
// rig fixture (emulator + rigd) on loopback.
#pragma once

#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../loopback_port.h"

namespace rig::daemon::test {

namespace fs = std::filesystem;
using rig::test_support::free_port;
using json = nlohmann::json;
using namespace std::chrono_literals;

inline std::string bin(const std::string& name) {
  return std::string(RIG_BIN_DIR) + "/" + name;
}

inline fs::path make_temp_dir(const std::string& tag) {
  std::string tmpl = (fs::temp_directory_path() / ("rigd-" + tag + "-XXXXXX")).string();
  if (!::mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
  return tmpl;
}

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// A datagram socket bound at `path`, as systemd's notify socket or
/// journald's (receive timeout `timeout`).
inline int bind_datagram_socket(const fs::path& path, std::chrono::milliseconds timeout = 100ms) {
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
  EXPECT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0) << path;
  timeval tv{static_cast<time_t>(timeout.count() / 1000),
             static_cast<suseconds_t>(timeout.count() % 1000 * 1000)};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  return fd;
}

/// A child process; killed (SIGKILL) if still running when destroyed.
class Process {
 public:
  Process(std::vector<std::string> argv, const fs::path& out_file,
          const std::vector<std::string>& env = {}) {
    out_ = out_file;
    pid_ = ::fork();
    if (pid_ == 0) {
      const int fd = ::open(out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(fd, 1);
      ::dup2(fd, 2);
      for (const auto& e : env) ::putenv(const_cast<char*>(e.c_str()));
      std::vector<char*> a;
      for (auto& s : argv) a.push_back(s.data());
      a.push_back(nullptr);
      ::execv(a[0], a.data());
      ::_exit(127);
    }
  }
  ~Process() {
    if (running()) {
      ::kill(pid_, SIGKILL);
      wait(5s);
    }
  }
  pid_t pid() const { return pid_; }
  bool running() {
    if (status_) return false;
    int st = 0;
    if (::waitpid(pid_, &st, WNOHANG) == pid_) {
      status_ = st;
      return false;
    }
    return true;
  }
  void signal(int sig) { ::kill(pid_, sig); }
  /// Exit code (or 128+signal); nullopt on timeout.
  std::optional<int> wait(std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (running()) {
      if (std::chrono::steady_clock::now() > end) return std::nullopt;
      std::this_thread::sleep_for(10ms);
    }
    return WIFEXITED(*status_) ? WEXITSTATUS(*status_) : 128 + WTERMSIG(*status_);
  }
  std::string output() const { return slurp(out_); }

 private:
  pid_t pid_ = -1;
  std::optional<int> status_;
  fs::path out_;
};

/// Runs a command to completion (bounded); returns (exit code, output).
inline std::pair<int, std::string> run(const std::vector<std::string>& argv, const fs::path& dir,
                                       std::chrono::milliseconds timeout = 30s) {
  static int n = 0;
  const fs::path out = dir / ("cmd-" + std::to_string(++n) + ".out");
  Process p(argv, out);
  const auto rc = p.wait(timeout);
  if (!rc) {
    p.signal(SIGKILL);
    p.wait(5s);
    return {-1, "timeout\n" + p.output()};
  }
  return {*rc, p.output()};
}

/// One line-JSON connection to a Unix or TCP socket (blocking, with timeouts).
class LineClient {
 public:
  static LineClient unix_socket(const fs::path& p) {
    LineClient c;
    c.fd_ = ::socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, p.c_str(), sizeof a.sun_path - 1);
    if (::connect(c.fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) c.close();
    c.set_timeout();
    return c;
  }
  static LineClient tcp(int port) {
    LineClient c;
    c.fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(c.fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) c.close();
    c.set_timeout();
    return c;
  }
  LineClient(LineClient&& o) noexcept : fd_(o.fd_), buf_(std::move(o.buf_)) { o.fd_ = -1; }
  ~LineClient() { close(); }
  bool ok() const { return fd_ >= 0; }
  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  bool send_raw(const std::string& s) {
    return ::send(fd_, s.data(), s.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(s.size());
  }
  /// Next line as JSON; null on EOF / timeout.
  json read() {
    for (;;) {
      const auto nl = buf_.find('\n');
      if (nl != std::string::npos) {
        std::string line = buf_.substr(0, nl);
        buf_.erase(0, nl + 1);
        return json::parse(line, nullptr, false);
      }
      char b[4096];
      const ssize_t n = ::recv(fd_, b, sizeof b, 0);
      if (n <= 0) return nullptr;
      buf_.append(b, static_cast<size_t>(n));
    }
  }
  json request(const json& j) {
    send_raw(j.dump() + "\n");
    return read();
  }

 private:
  LineClient() = default;
  void set_timeout() {
    if (fd_ < 0) return;
    timeval tv{10, 0};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  int fd_ = -1;
  std::string buf_;
};

/// `rigsim serve --scenario paper` (site g = 9.8 m/s^2, w_ie = 15.04107 deg/h,
/// Table 2 errors, paper noise) + rigd on loopback ports in a temp dir.
struct RigFixture {
  fs::path dir;
  int modbus_port = 0, can_port = 0;
  int gpio_port = 0;  ///< > 0: the emulator serves its GPIO lines here and rigd reads them (sim:)
  /// > 0: rigd reaches that link through this port instead (a test's proxy).
  int modbus_via = 0, can_via = 0, gpio_via = 0;
  double time_scale = 100, imu_rate_hz = 100;
  double preflight_s = 2;  ///< [rig] preflight_s (sensor s)
  std::string plan_extra;  ///< extra [plan] lines
  std::string rig_extra;   ///< extra [rig] lines
  std::string control_extra;
  std::string storage_extra;      ///< extra [storage] lines
  std::string calibration_extra;  ///< [calibration] lines ("" = no such section)
  /// The turntable transport (the emulator serves it, rigd drives it); "" =
  /// Modbus TCP on modbus_port.
  std::string turntable_spec;
  std::unique_ptr<Process> emulator, rigd;

  explicit RigFixture(const std::string& tag) : dir(make_temp_dir(tag)) {
    modbus_port = free_port();
    can_port = free_port();
  }
  ~RigFixture() {
    rigd.reset();
    emulator.reset();
    std::error_code ec;
    if (!::testing::Test::HasFailure()) fs::remove_all(dir, ec);
  }
  fs::path socket() const { return dir / "rigd.sock"; }
  std::string turntable() const {
    return turntable_spec.empty() ? "modbus-tcp:127.0.0.1:" + std::to_string(modbus_port)
                                  : turntable_spec;
  }
  std::string gpio_address() const { return "127.0.0.1:" + std::to_string(gpio_port); }
  /// `rigsim gpio ADDRESS args...` against the emulator's lines.
  std::pair<int, std::string> rigsim_gpio(const std::vector<std::string>& args) {
    std::vector<std::string> a = {bin("rigsim"), "gpio", gpio_address()};
    a.insert(a.end(), args.begin(), args.end());
    return run(a, dir, 10s);
  }
  fs::path runs() const { return dir / "runs"; }
  fs::path config() const { return dir / "rigd.toml"; }

  void start_emulator(const std::vector<std::string>& extra = {}) {
    std::vector<std::string> a = {
        bin("rigsim"),  "serve",
        "--scenario",   "paper",
        "--modbus",     turntable(),
        "--imu",        "socketcand:127.0.0.1:" + std::to_string(can_port) + ":can0",
        "--time-scale", std::to_string(time_scale),
        "--imu-rate",   std::to_string(imu_rate_hz),
        "--truth-out",  (dir / "truth.json").string()};
    if (gpio_port > 0) {
      a.push_back("--gpio");
      a.push_back(gpio_address());
    }
    a.insert(a.end(), extra.begin(), extra.end());
    emulator = std::make_unique<Process>(a, dir / "emulator.log");
    for (int i = 0; i < 200 && !fs::exists(dir / "truth.json"); ++i)
      std::this_thread::sleep_for(10ms);
  }
  void write_config() {
    std::ofstream o(config());
    auto via = [](int proxy, int port) { return std::to_string(proxy > 0 ? proxy : port); };
    const std::string table = turntable_spec.empty()
                                  ? "modbus-tcp:127.0.0.1:" + via(modbus_via, modbus_port)
                                  : turntable_spec;
    o << "[rig]\nturntable = \"" << table << "\"\n"
      << "imu = \"socketcand:127.0.0.1:" << via(can_via, can_port) << ":can0\"\n"
      << "gpio = \""
      << (gpio_port > 0 ? "sim:127.0.0.1:" + via(gpio_via, gpio_port) : std::string("emulated"))
      << "\"\nimu_rate_hz = " << imu_rate_hz << "\n"
      << "table_poll_s = 0.002\npreflight_s = " << preflight_s << "\n"
      << rig_extra << "[site]\nlatitude_deg = 45.0\ngravity_mps2 = 9.8\nearth_rate_dph = 15.04107\n"
      << "[plan]\nalign_s = 20\ndwell_s = 20\nrate_dps = 1\naccel_dps2 = 5\nmove_rate_dps = 10\n"
      << plan_extra << "[storage]\ndir = \"" << runs().string() << "\"\n"
      << storage_extra << "[control]\nunix = \"" << socket().string() << "\"\n"
      << control_extra << (calibration_extra.empty() ? "" : "[calibration]\n" + calibration_extra);
  }
  void start_rigd(const std::vector<std::string>& env = {}, const std::string& log = "rigd.log") {
    if (!fs::exists(config())) write_config();
    rigd = std::make_unique<Process>(
        std::vector<std::string>{bin("rigd"), "--config", config().string()}, dir / log, env);
  }
  /// Waits until rigd answers status with the rig ready.
  bool wait_ready(std::chrono::milliseconds timeout = 20s) { return wait_ready_is(true, timeout); }
  json request(const json& j) {
    auto c = LineClient::unix_socket(socket());
    c.read();
    return c.request(j);
  }
  std::pair<int, std::string> rigctl(std::vector<std::string> args,
                                     std::chrono::milliseconds timeout = 60s) {
    std::vector<std::string> a = {bin("rigctl"), "--socket", socket().string()};
    a.insert(a.end(), args.begin(), args.end());
    return run(a, dir, timeout);
  }
  /// Polls status every `poll` until `pred(whole status reply)` holds;
  /// false on timeout. The one polling loop of the test rigs.
  template <class Pred>
  bool wait_status(Pred pred, std::chrono::milliseconds timeout,
                   std::chrono::milliseconds poll = 50ms) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      const json s = request({{"cmd", "status"}});
      if (s.is_object() && pred(s)) return true;
      std::this_thread::sleep_for(poll);
    }
    return false;
  }
  /// Polls status until rig.ready equals `want` (absent matches neither).
  bool wait_ready_is(bool want, std::chrono::milliseconds timeout) {
    return wait_status(
        [&](const json& s) { return s.value("rig", json::object()).value("ready", !want) == want; },
        timeout);
  }
  /// Polls status until `pred(run status)` holds; false on timeout.
  template <class Pred>
  bool wait_run(Pred pred, std::chrono::milliseconds timeout = 60s) {
    return wait_status(
        [&](const json& s) { return s.contains("run") && s["run"].is_object() && pred(s["run"]); },
        timeout, 5ms);
  }
};

/// Waits (up to 10 s) for the final outcome.json (after the end-of-run solve).
inline json final_outcome(const fs::path& dir) {
  json oc;
  for (int i = 0; i < 500; ++i) {
    oc = json::parse(slurp(dir / "outcome.json"), nullptr, false);
    if (oc.is_object() && oc.value("solve", "") != "pending") break;
    std::this_thread::sleep_for(20ms);
  }
  return oc;
}

}  // namespace rig::daemon::test
