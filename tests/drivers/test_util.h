#pragma once
#include <unistd.h>

#include <chrono>
#include <functional>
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
}  // namespace rig::test
