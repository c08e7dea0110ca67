// Emulated GPIO lines over TCP, protocol rig-gpio/1 (proto/gpio-tcp.md):
// newline-delimited ASCII. The server (`rigsim serve --gpio HOST:PORT`)
// owns the lines; it sends a banner, then a `state` line on connect, on
// every change and as a heartbeat. Clients (rigd's `sim:` GPIO backend,
// `rigsim gpio`) send `set` lines.
//
//   server:  rig-gpio/1
//            state seq=7 estop=0 interlock=1 ready=1 t_s=12.5 mono_ns=123456789
//   client:  set estop=1 interlock=0          (any subset of the three lines)
//   server:  error set: "foo" is not a line; use estop, interlock or ready
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace rig::proto::gpio {

inline constexpr const char* kBanner = "rig-gpio/1";
inline constexpr std::size_t kMaxLine =
    256;  ///< longest line either side sends (bytes, '\n' included)
inline constexpr int kHeartbeatMs =
    50;  ///< the server repeats the state at least this often (wall ms)
inline constexpr int kStaleMs =
    500;  ///< a client that heard nothing for this long treats the lines as lost (wall ms)

/// The lines' levels. estop: true = pressed; interlock: true = closed (safe);
/// ready: rigd's "rig ready" output.
struct Levels {
  bool estop = false;
  bool interlock = true;
  bool ready = false;
  bool operator==(const Levels&) const = default;
};

struct State {
  uint64_t seq = 0;  ///< increments at every change of a level
  Levels levels;
  double t_s = 0.0;  ///< emulator's simulated time of the latest change (s)
  int64_t mono_ns =
      0;  ///< server's CLOCK_MONOTONIC at the latest change (ns); same clock host-wide
};

/// A `set` request: the lines it names.
struct Set {
  std::optional<bool> estop, interlock, ready;
};

std::string format_state(const State& s);  ///< one line, '\n' included
std::string format_set(const Set& s);      ///< one line, '\n' included
/// Parses a `state` line (without '\n'); nullopt if it is not one.
std::optional<State> parse_state(std::string_view line);
/// Parses a `set` line (without '\n'). On a bad line returns nullopt and
/// puts the reason (naming the field and the fix) in `error`.
std::optional<Set> parse_set(std::string_view line, std::string& error);

}  // namespace rig::proto::gpio
