// The systemd notify protocol without libsystemd: one datagram per message
// on the AF_UNIX socket named by $NOTIFY_SOCKET ("@name" = abstract).
// See sd_notify(3). Outside systemd (no NOTIFY_SOCKET) every call is a no-op.
#pragma once

#include <chrono>
#include <string>
#include <string_view>

namespace rig::daemon {

class Notifier {
 public:
  /// Reads NOTIFY_SOCKET, WATCHDOG_USEC and WATCHDOG_PID from the environment.
  Notifier();
  ~Notifier();
  Notifier(const Notifier&) = delete;
  Notifier& operator=(const Notifier&) = delete;

  bool enabled() const { return fd_ >= 0; }
  /// Sends `state` (e.g. "READY=1\nSTATUS=listening"); false when not sent.
  bool notify(std::string_view state);
  bool ready(std::string_view status) { return notify("READY=1\nSTATUS=" + std::string(status)); }
  bool status(std::string_view s) { return notify("STATUS=" + std::string(s)); }
  bool watchdog() { return notify("WATCHDOG=1"); }
  bool stopping() { return notify("STOPPING=1"); }
  /// Watchdog interval requested for this process; zero when off.
  std::chrono::microseconds watchdog_interval() const { return watchdog_; }

 private:
  int fd_ = -1;
  std::string path_;  ///< socket path (leading NUL for abstract)
  std::chrono::microseconds watchdog_{0};
};

}  // namespace rig::daemon
