// socketcand's ASCII protocol, the subset rig uses (raw mode), as a codec
// shared by the client transport (drivers) and the server (sim/serve).
//
//   server -> client on connect:   < hi >
//   client: < open BUS >           server: < ok >   (or < error ... >)
//   client: < rawmode >            server: < ok >
//   server -> client per frame:    < frame ID SECS.USECS DATA >
//       ID hex (3 digits standard, 8 extended), DATA bytes as hex pairs, no spaces
//   client -> server to transmit:  < send ID LEN B0 B1 ... >   (all hex)
//
// Messages are '<' ... '>' tokens; the server sends them back to back
// ("...>< frame ..."), and the receiver ignores anything between them.
// Parsing and formatting allocate nothing.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string_view>

#include "rig/proto/can_frame.h"

namespace rig::proto::scd {

/// Longest message rig produces or accepts ("< frame 1FFFFFFF 4294967295.999999 " + 16 + " >").
inline constexpr size_t kMaxMessage = 128;

/// Result of scanning a receive buffer for one message.
struct Scan {
  size_t consumed = 0;    ///< bytes the caller may drop
  bool found = false;     ///< `msg` holds a complete message
  bool overlong = false;  ///< a message exceeded kMaxMessage; it was dropped
};

/// Finds the next complete "< ... >" message in buf[0..n) and sets `msg` to
/// the text between the brackets, trimmed. Garbage before '<' is skipped;
/// a partial message is left unconsumed.
inline Scan next_message(const char* buf, size_t n, std::string_view& msg) {
  size_t i = 0;
  while (i < n && buf[i] != '<') ++i;
  if (i == n) return {n, false, false};
  size_t j = i + 1;
  while (j < n && buf[j] != '>') ++j;
  if (j == n) return n - i > kMaxMessage ? Scan{n, false, true} : Scan{i, false, false};
  size_t a = i + 1, b = j;
  while (a < b && buf[a] == ' ') ++a;
  while (b > a && buf[b - 1] == ' ') --b;
  msg = std::string_view(buf + a, b - a);
  return {j + 1, true, false};
}

inline int hexval(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

inline bool parse_hex_u32(std::string_view t, uint32_t& v) {
  if (t.empty() || t.size() > 8) return false;
  v = 0;
  for (char c : t) {
    const int h = hexval(c);
    if (h < 0) return false;
    v = (v << 4) | static_cast<uint32_t>(h);
  }
  return true;
}

/// Splits off the next space-separated token of `s`.
inline std::string_view token(std::string_view& s) {
  while (!s.empty() && s.front() == ' ') s.remove_prefix(1);
  size_t k = 0;
  while (k < s.size() && s[k] != ' ') ++k;
  auto t = s.substr(0, k);
  s.remove_prefix(k);
  return t;
}

/// Parses the body of a "frame ID SECS.USECS DATA" message into `f`.
inline bool parse_frame(std::string_view body, CanFrame& f) {
  if (token(body) != "frame") return false;
  const auto id = token(body);
  const auto ts = token(body);
  const auto data = token(body);
  if (!token(body).empty() || ts.empty()) return false;
  uint32_t v = 0;
  if (!parse_hex_u32(id, v)) return false;
  f.flags = id.size() > 3 ? CanFrame::kExtended : 0;
  f.id = v & (f.flags ? kCanEffMask : kCanSffMask);
  if (data.size() % 2 != 0 || data.size() > 16) return false;
  f.len = static_cast<uint8_t>(data.size() / 2);
  for (size_t i = 0; i < f.len; ++i) {
    const int hi = hexval(data[2 * i]), lo = hexval(data[2 * i + 1]);
    if (hi < 0 || lo < 0) return false;
    f.data[i] = static_cast<uint8_t>(hi << 4 | lo);
  }
  return true;
}

/// Parses the body of a "send ID LEN B0 B1 ..." message into `f`.
inline bool parse_send(std::string_view body, CanFrame& f) {
  if (token(body) != "send") return false;
  const auto id = token(body);
  uint32_t v = 0, len = 0;
  if (!parse_hex_u32(id, v) || !parse_hex_u32(token(body), len) || len > 8) return false;
  f.flags = id.size() > 3 ? CanFrame::kExtended : 0;
  f.id = v & (f.flags ? kCanEffMask : kCanSffMask);
  f.len = static_cast<uint8_t>(len);
  for (uint32_t i = 0; i < len; ++i) {
    uint32_t b = 0;
    if (!parse_hex_u32(token(body), b) || b > 0xFF) return false;
    f.data[i] = static_cast<uint8_t>(b);
  }
  return token(body).empty();
}

/// Writes "< frame ID SECS.USECS DATA >" with nothing after the '>', as the
/// real socketcand does (python-can warns "Bad data" for anything between
/// messages); returns its length. `buf` must hold kMaxMessage bytes.
inline size_t format_frame(char* buf, const CanFrame& f, uint64_t t_us) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  int n = std::snprintf(buf, kMaxMessage,
                        f.extended() ? "< frame %08X %llu.%06llu " : "< frame %03X %llu.%06llu ",
                        f.id, static_cast<unsigned long long>(t_us / 1000000),
                        static_cast<unsigned long long>(t_us % 1000000));
  size_t k = static_cast<size_t>(n);
  for (size_t i = 0; i < f.len && i < 8; ++i) {
    buf[k++] = kHex[f.data[i] >> 4];
    buf[k++] = kHex[f.data[i] & 15];
  }
  buf[k++] = ' ';
  buf[k++] = '>';
  return k;
}

/// Writes "< send ID LEN B0 ... > "; returns its length.
inline size_t format_send(char* buf, const CanFrame& f) {
  int n = std::snprintf(buf, kMaxMessage, f.extended() ? "< send %08X %X" : "< send %03X %X", f.id,
                        static_cast<unsigned>(f.len));
  size_t k = static_cast<size_t>(n);
  for (size_t i = 0; i < f.len && i < 8; ++i)
    k += static_cast<size_t>(std::snprintf(buf + k, kMaxMessage - k, " %02X", f.data[i]));
  buf[k++] = ' ';
  buf[k++] = '>';
  buf[k++] = ' ';
  return k;
}

}  // namespace rig::proto::scd
