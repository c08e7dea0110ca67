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

/// Waits until fd takes more output; false on timeout. Throws on poll error.
bool wait_writable(int fd, std::chrono::milliseconds timeout);

/// How long a write may wait for a peer (or a serial line) that does not
/// take output before it counts as a dead link.
inline constexpr std::chrono::milliseconds kWriteTimeout{1000};

/// Writes all of buf to a socket (SIGPIPE-free); throws DriverError on
/// error, when the peer is gone, or when it takes nothing for `timeout`
/// (a peer that stopped reading never blocks the caller for good).
void write_all(int fd, const char* buf, size_t n, const std::string& what,
               std::chrono::milliseconds timeout = kWriteTimeout);

/// The same for a serial line or pty opened O_NONBLOCK.
void write_all_serial(int fd, const char* buf, size_t n, const std::string& what,
                      std::chrono::milliseconds timeout = kWriteTimeout);

std::string errno_text(int err);

}  // namespace rig::drivers::net
