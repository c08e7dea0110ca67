// A classic CAN frame as every transport carries it (drivers/can_transport.h).
#pragma once

#include <array>
#include <cstdint>
#include <cstring>

namespace rig::proto {

inline constexpr uint32_t kCanSffMask = 0x7FFu;       ///< 11-bit identifier
inline constexpr uint32_t kCanEffMask = 0x1FFFFFFFu;  ///< 29-bit identifier

struct CanFrame {
  enum Flag : uint8_t { kExtended = 1u << 0, kRemote = 1u << 1 };
  uint32_t id = 0;    ///< identifier, without flag bits
  uint8_t len = 0;    ///< data length 0..8 (bytes)
  uint8_t flags = 0;  ///< Flag set
  std::array<uint8_t, 8> data{};

  bool extended() const { return (flags & kExtended) != 0; }
  bool remote() const { return (flags & kRemote) != 0; }
  friend bool operator==(const CanFrame& a, const CanFrame& b) {
    return a.id == b.id && a.len == b.len && a.flags == b.flags &&
           std::memcmp(a.data.data(), b.data.data(), a.len) == 0;
  }
};

}  // namespace rig::proto
