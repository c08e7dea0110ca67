// 32- and 64-bit values carried in 16-bit Modbus registers, with a
// documented, configurable word order (proto/modbus-turntable.md, "Word
// order"). Written here, not taken from libmodbus: its 3.1.6 float helpers
// do not round-trip. Bits are moved with std::bit_cast, never through
// arithmetic, so every float (NaN payloads included) survives unchanged.
#pragma once

#include <array>
#include <bit>
#include <cstdint>
#include <optional>
#include <string_view>

namespace rig::proto {

/// Order of the 16-bit words of a multi-register value. Bytes inside one
/// register are always big-endian (the Modbus rule).
enum class WordOrder {
  high_first,  ///< "ABCD": most significant word at the lowest address (default)
  low_first,   ///< "CDAB": least significant word at the lowest address
};

/// "high-first"/"abcd" or "low-first"/"cdab"; nullopt otherwise.
inline std::optional<WordOrder> parse_word_order(std::string_view s) {
  if (s == "high-first" || s == "abcd" || s == "ABCD") return WordOrder::high_first;
  if (s == "low-first" || s == "cdab" || s == "CDAB") return WordOrder::low_first;
  return std::nullopt;
}
inline constexpr std::string_view word_order_name(WordOrder o) {
  return o == WordOrder::high_first ? "high-first" : "low-first";
}

// ---- 32 bit: two registers --------------------------------------------------

inline constexpr void put_u32(uint16_t* regs, uint32_t v, WordOrder o) {
  const auto hi = static_cast<uint16_t>(v >> 16), lo = static_cast<uint16_t>(v & 0xFFFFu);
  regs[0] = o == WordOrder::high_first ? hi : lo;
  regs[1] = o == WordOrder::high_first ? lo : hi;
}
inline constexpr uint32_t get_u32(const uint16_t* regs, WordOrder o) {
  const uint32_t a = regs[0], b = regs[1];
  return o == WordOrder::high_first ? (a << 16) | b : (b << 16) | a;
}
inline constexpr void put_i32(uint16_t* regs, int32_t v, WordOrder o) {
  put_u32(regs, static_cast<uint32_t>(v), o);
}
inline constexpr int32_t get_i32(const uint16_t* regs, WordOrder o) {
  return static_cast<int32_t>(get_u32(regs, o));
}
inline constexpr void put_f32(uint16_t* regs, float v, WordOrder o) {
  put_u32(regs, std::bit_cast<uint32_t>(v), o);
}
inline constexpr float get_f32(const uint16_t* regs, WordOrder o) {
  return std::bit_cast<float>(get_u32(regs, o));
}

// ---- 64 bit: four registers -------------------------------------------------

inline constexpr void put_u64(uint16_t* regs, uint64_t v, WordOrder o) {
  for (int i = 0; i < 4; ++i) {
    const auto w = static_cast<uint16_t>(v >> (16 * (3 - i)));  // i = 0: most significant
    regs[o == WordOrder::high_first ? i : 3 - i] = w;
  }
}
inline constexpr uint64_t get_u64(const uint16_t* regs, WordOrder o) {
  uint64_t v = 0;
  for (int i = 0; i < 4; ++i) v = (v << 16) | regs[o == WordOrder::high_first ? i : 3 - i];
  return v;
}
inline constexpr void put_i64(uint16_t* regs, int64_t v, WordOrder o) {
  put_u64(regs, static_cast<uint64_t>(v), o);
}
inline constexpr int64_t get_i64(const uint16_t* regs, WordOrder o) {
  return static_cast<int64_t>(get_u64(regs, o));
}

}  // namespace rig::proto
