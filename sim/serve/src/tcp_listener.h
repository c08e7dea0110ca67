// A listening TCP socket for the emulator's servers (internal to sim/serve).
#pragma once

#include <cstdint>
#include <string>

namespace rig::sim::serve {

/// Binds and listens on host:port (IPv4 or IPv6, SO_REUSEADDR, close on
/// exec); returns the fd and sets `bound_port` (the kernel's pick for port
/// 0). Throws DriverError naming `what` and the cause.
int listen_tcp(const std::string& host, int port, const std::string& what, uint16_t& bound_port);

}  // namespace rig::sim::serve
