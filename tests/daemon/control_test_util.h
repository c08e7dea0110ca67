// Helpers for the control-socket tests: private secret files and waiting
// for rigd's listeners.
#pragma once

#include "daemon_test_util.h"

namespace rig::daemon::test {

/// Writes `text` to `p`, readable by its owner only (as rigd asks of secrets).
inline void write_private(const fs::path& p, const std::string& text) {
  std::ofstream(p) << text;
  fs::permissions(p, fs::perms::owner_read | fs::perms::owner_write);
}

/// Waits until rigd accepts on the TCP port (and on its Unix socket when
/// `unix_too`); false after 5 s.
inline bool listeners_up(const RigFixture& rig, int tcp_port, bool unix_too = true) {
  for (int i = 0; i < 500; ++i) {
    const bool u = !unix_too || LineClient::unix_socket(rig.socket()).ok();
    if (u && LineClient::tcp(tcp_port).ok()) return true;
    std::this_thread::sleep_for(10ms);
  }
  return false;
}

}  // namespace rig::daemon::test
