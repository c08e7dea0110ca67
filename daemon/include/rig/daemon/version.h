// rigd's version and its control protocol's name.
#pragma once

#include <cstddef>

namespace rig::daemon {

inline constexpr const char* kVersion = "0.1.0";
inline constexpr const char* kProtocol = "rigd-control/1";
/// Longest request line accepted (bytes, newline included).
inline constexpr std::size_t kMaxRequestLine = 16384;

}  // namespace rig::daemon
