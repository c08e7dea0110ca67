// Small socket helpers shared by the TCP-based drivers (internal).
#pragma once

#include <chrono>
#include <string>

namespace rig::drivers::net {

/// Connects a TCP socket to host:port within `timeout`; returns the fd.
/// Throws DriverError naming `what` and the cause (refused, timeout, DNS).
int tcp_connect(const std::string& host, int port, std::chrono::milliseconds timeout,
                const std::string& what);

/// Waits until fd is readable; false on timeout. Throws on poll error.
bool wait_readable(int fd, std::chrono::milliseconds timeout);

/// Writes all of buf; throws DriverError on error or when the peer is gone.
void write_all(int fd, const char* buf, size_t n, const std::string& what);

std::string errno_text(int err);

}  // namespace rig::drivers::net
