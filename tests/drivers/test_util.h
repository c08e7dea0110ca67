#pragma once
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <future>
#include <memory>
#include <stdexcept>
#include <string>
#include <system_error>
#include <thread>

namespace rig::test {
/// A loopback port unlikely to collide between parallel test processes.
inline int test_port(int salt) {
  return 20000 + (static_cast<int>(getpid()) * 7 + salt * 131) % 30000;
}
/// Polls `cond` every 5 ms for at most `timeout`.
inline bool wait_for(const std::function<bool()>& cond, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (cond()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return cond();
}

/// Runs a command (`f` takes its completion callback) and waits at most
/// `limit` for the completion's text ("" = ok).
template <class F>
std::string run(F&& f, std::chrono::seconds limit = std::chrono::seconds(10)) {
  auto p = std::make_shared<std::promise<std::string>>();
  auto fut = p->get_future();
  f([p](const std::string& e) { p->set_value(e); });
  if (fut.wait_for(limit) != std::future_status::ready) return "completion never came";
  return fut.get();
}

/// A socat pty pair, `a()` and `b()` its two ends (a device on one, the
/// driver on the other); socat stops and the links go with the object.
class PtyPair {
 public:
  explicit PtyPair(const std::string& tag)
      : dir_(std::filesystem::temp_directory_path() /
             (tag + "-" + std::to_string(getpid()) + "-" + std::to_string(++count()))) {}
  ~PtyPair() {
    if (pid_ > 0) {
      // socat sometimes takes SIGTERM and stays in select() (seen once in
      // ctest -j2, 9.5 min): SIGKILL after 2 s.
      kill(pid_, SIGTERM);
      if (!wait_for([&] { return waitpid(pid_, nullptr, WNOHANG) == pid_; },
                    std::chrono::seconds(2))) {
        kill(pid_, SIGKILL);
        waitpid(pid_, nullptr, 0);
      }
    }
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  PtyPair(const PtyPair&) = delete;
  PtyPair& operator=(const PtyPair&) = delete;
  /// Starts socat; "" once both ends exist, or why the pair cannot be made
  /// here (socat not installed, to skip on). Throws if socat fails.
  std::string start() {
    if (access("/usr/bin/socat", X_OK) != 0) return "socat not installed (/usr/bin/socat)";
    std::filesystem::create_directories(dir_);
    pid_ = fork();
    if (pid_ == 0) {
      execl("/usr/bin/socat", "socat", ("pty,raw,echo=0,link=" + a()).c_str(),
            ("pty,raw,echo=0,link=" + b()).c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    if (!wait_for([&] { return std::filesystem::exists(a()) && std::filesystem::exists(b()); },
                  std::chrono::seconds(5)))
      throw std::runtime_error("socat did not create the pty pair in " + dir_.string());
    return "";
  }
  std::string a() const { return (dir_ / "a").string(); }
  std::string b() const { return (dir_ / "b").string(); }

 private:
  static int& count() {
    static int n = 0;
    return n;
  }
  std::filesystem::path dir_;
  pid_t pid_ = -1;
};
}  // namespace rig::test
