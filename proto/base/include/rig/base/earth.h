// Earth model: WGS-84 normal gravity and Earth rate in the ENU nav frame.
#pragma once

#include <cmath>

#include "rig/base/rotation.h"
#include "rig/base/units.h"

namespace rig {

/// WGS-84 normal gravity (m/s^2) at geodetic latitude lat (rad) and
/// ellipsoidal height h (m): Somigliana's formula with the free-air
/// correction to second order in h.
inline double wgs84_normal_gravity(double lat_rad, double height_m) {
  constexpr double ge = 9.7803253359;        // equatorial normal gravity (m/s^2)
  constexpr double k = 0.00193185265241;     // Somigliana constant (-)
  constexpr double e2 = 0.00669437999013;    // first eccentricity squared (-)
  constexpr double a = 6378137.0;            // semi-major axis (m)
  constexpr double f = 1.0 / 298.257223563;  // flattening (-)
  constexpr double m = 0.00344978600308;     // w^2 a^2 b / GM (-)
  const double s2 = std::sin(lat_rad) * std::sin(lat_rad);
  const double g0 = ge * (1.0 + k * s2) / std::sqrt(1.0 - e2 * s2);
  return g0 * (1.0 - 2.0 / a * (1.0 + f + m - 2.0 * f * s2) * height_m +
               3.0 / (a * a) * height_m * height_m);
}

/// Site constants every part of the pipeline needs.
struct Site {
  double latitude_rad = 45.0 * kDeg;          ///< geodetic latitude (rad)
  double height_m = 0.0;                      ///< ellipsoidal height (m)
  double gravity_mps2 = 9.8;                  ///< magnitude of g at the site (m/s^2)
  double earth_rate_radps = kEarthRateWgs84;  ///< w_ie (rad/s)

  /// Earth rate in nav (ENU): w_ie * [0, cos(lat), sin(lat)] (rad/s).
  Vec3 w_ie_n() const {
    return earth_rate_radps * Vec3(0.0, std::cos(latitude_rad), std::sin(latitude_rad));
  }
  /// Gravity in nav: [0, 0, -g] (m/s^2).
  Vec3 g_n() const { return Vec3(0.0, 0.0, -gravity_mps2); }
};

}  // namespace rig
