// HOST:PORT parsing; see host_port.h.
#include "rig/base/host_port.h"

#include <charconv>

#include "rig/base/input_error.h"

namespace rig {

std::optional<HostPort> try_parse_host_port(std::string_view s, std::string& why, PortZero zero) {
  HostPort hp;
  std::string_view rest;
  if (s.starts_with('[')) {
    const size_t close = s.find(']');
    if (close == std::string_view::npos) {
      why = "the '[' of an IPv6 address has no ']'";
      return std::nullopt;
    }
    hp.host = std::string(s.substr(1, close - 1));
    if (hp.host.empty() || hp.host.find(':') == std::string::npos) {
      why = "brackets hold an IPv6 address, not \"" + hp.host + "\"";
      return std::nullopt;
    }
    rest = s.substr(close + 1);
    if (!rest.starts_with(':')) {
      why = "no :PORT after the address";
      return std::nullopt;
    }
  } else {
    const size_t colon = s.find(':');
    if (colon == std::string_view::npos) {
      why = "no :PORT after the host";
      return std::nullopt;
    }
    hp.host = std::string(s.substr(0, colon));
    rest = s.substr(colon);
    if (rest.find(':', 1) != std::string_view::npos) {
      why = "an IPv6 address goes in brackets, e.g. [::1]:7700";
      return std::nullopt;
    }
  }
  if (hp.host.empty()) {
    why = "the host is empty";
    return std::nullopt;
  }
  const std::string_view p = rest.substr(1);
  const long lo = zero == PortZero::any_free ? 0 : 1;
  long v = -1;
  const auto [end, ec] = std::from_chars(p.data(), p.data() + p.size(), v);
  if (p.empty() || p.front() == '-' || ec != std::errc() || end != p.data() + p.size() || v < lo ||
      v > 65535) {
    why = "port \"" + std::string(p) + "\" is not a number in " + std::to_string(lo) + "..65535";
    return std::nullopt;
  }
  hp.port = static_cast<uint16_t>(v);
  return hp;
}

HostPort parse_host_port(std::string_view s, std::string_view what, PortZero zero) {
  std::string why;
  auto hp = try_parse_host_port(s, why, zero);
  if (!hp)
    throw InputError(std::string(what) + " \"" + std::string(s) + "\": " + why +
                     "; use HOST:PORT, e.g. 127.0.0.1:7700 or [::1]:7700");
  return *hp;
}

size_t host_port_length(std::string_view s) {
  size_t from = 0;
  if (s.starts_with('[')) {
    const size_t close = s.find(']');
    if (close == std::string_view::npos) return s.size();
    from = close;
  }
  const size_t port_colon = s.find(':', from);
  if (port_colon == std::string_view::npos) return s.size();
  const size_t after = s.find(':', port_colon + 1);
  return after == std::string_view::npos ? s.size() : after;
}

std::string to_string(const HostPort& hp) {
  const bool v6 = hp.host.find(':') != std::string::npos;
  return (v6 ? "[" + hp.host + "]" : hp.host) + ":" + std::to_string(hp.port);
}

}  // namespace rig
