// Unit constants. SI inside the code; these convert at the edges only:
// `0.01 * kDegPerHour` is 0.01 deg/h in rad/s, `x / kPpm` prints ppm.
#pragma once

#include <numbers>

namespace rig {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kDeg = kPi / 180.0;                 ///< one degree (rad)
inline constexpr double kArcmin = kDeg / 60.0;              ///< one arc minute (rad)
inline constexpr double kArcsec = kDeg / 3600.0;            ///< one arc second (rad)
inline constexpr double kDegPerHour = kDeg / 3600.0;        ///< 1 deg/h (rad/s)
inline constexpr double kDegPerSecond = kDeg;               ///< 1 deg/s (rad/s)
inline constexpr double kStandardGravity = 9.80665;         ///< g0 (m/s^2)
inline constexpr double kMicroG = 1e-6 * kStandardGravity;  ///< 1 ug (m/s^2)
inline constexpr double kPpm = 1e-6;                        ///< one part per million (-)
inline constexpr double kEarthRateWgs84 = 7.2921151467e-5;  ///< w_ie (rad/s)

}  // namespace rig
