// The one HOST:PORT parser of every program: rigd's [control] tcp, rigctl
// --tcp, the transports modbus-tcp:HOST:PORT, socketcand:HOST:PORT:BUS and
// sim:HOST:PORT, `rigsim serve --gpio` and `rigsim gpio`.
//   HOST:PORT     HOST a name or an IPv4 address, not empty, no ':'
//   [V6]:PORT     an IPv6 address goes in brackets (::1 alone is refused:
//                 its last ':' cannot be told from the port's)
//   PORT          decimal 1..65535 (0 too where a listener may take any free
//                 port), no sign, no spaces
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace rig {

struct HostPort {
  std::string host;  ///< without the brackets of an IPv6 address
  uint16_t port = 0;
};

/// PortZero::any_free: a listener, where port 0 asks for any free port.
enum class PortZero { refused, any_free };

/// Parses `s`; on failure returns nullopt and puts the reason in `why`
/// (e.g. "port \"x\" is not a number in 1..65535"), for callers that
/// word their own message.
std::optional<HostPort> try_parse_host_port(std::string_view s, std::string& why,
                                            PortZero zero = PortZero::refused);

/// Parses `s`; throws InputError `<what> "<s>": <why>; use HOST:PORT, e.g.
/// 127.0.0.1:7700 or [::1]:7700`.
HostPort parse_host_port(std::string_view s, std::string_view what,
                         PortZero zero = PortZero::refused);

/// Length of the HOST:PORT at the start of `s` when more ":FIELD"s follow
/// it (socketcand:HOST:PORT:BUS): up to the ':' after the port, or all of s.
size_t host_port_length(std::string_view s);

/// "HOST:PORT", brackets around an IPv6 host.
std::string to_string(const HostPort& hp);

}  // namespace rig
