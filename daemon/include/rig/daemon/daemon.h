// rigd: the event loop that owns the rig (turntable, IMU stream, GPIO
// safety), the control server, the current run and the systemd notify
// channel. Blocking work (connecting, solving) runs on worker threads that
// post back to the loop.
#pragma once

#include <memory>

#include "rig/daemon/config.h"

namespace rig::daemon {

class Daemon {
 public:
  explicit Daemon(Config cfg);
  ~Daemon();
  /// Runs until SIGTERM/SIGINT; returns the exit code. Throws
  /// std::runtime_error when a listener cannot be bound.
  int run();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rig::daemon
