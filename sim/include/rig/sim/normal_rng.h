// The emulator's random source: standard normal deviates from a
// xoshiro256++ stream (seeded through splitmix64) by the ziggurat method
// (Marsaglia & Tsang 2000, 256 layers). About five times faster than
// std::normal_distribution over std::mt19937_64, which matters when a
// Monte-Carlo study draws ~10^9 deviates; deterministic for a seed on every
// platform (no library-defined distribution in the stream).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

namespace rig::sim {

class NormalRng {
 public:
  explicit NormalRng(uint64_t seed);

  /// Next 64 uniformly distributed bits (xoshiro256++).
  uint64_t next_u64() {
    const uint64_t out = rotl(s_[0] + s_[3], 23) + s_[0];
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return out;
  }
  /// Uniform in (0, 1): 53 random bits, never 0.
  double uniform_open() { return (static_cast<double>(next_u64() >> 11) + 0.5) * 0x1.0p-53; }

  /// A standard normal deviate (mean 0, variance 1).
  double normal() {
    for (;;) {
      const uint64_t bits = next_u64();
      const int layer = static_cast<int>(bits & 0xFF);
      // Signed uniform in (-1, 1) from the upper 53 bits.
      const double u = (static_cast<double>(bits >> 11) + 0.5) * 0x1.0p-52 - 1.0;
      const Tables& t = tables();
      const double z = u * t.x[layer];
      if (std::abs(z) < t.x[layer + 1]) return z;  // inside the layer's core rectangle
      const double r = normal_slow(layer, z);
      if (!std::isnan(r)) return r;  // accepted (NaN: rejected, draw again)
    }
  }

  static constexpr int kLayers = 256;

 private:
  struct Tables {
    std::array<double, kLayers + 1> x;  ///< layer widths, x[0] base strip, x[kLayers] = 0
    std::array<double, kLayers + 1> f;  ///< exp(-x^2 / 2)
  };
  static const Tables& tables();
  /// The rare wedge and tail cases; NaN when the point is rejected.
  double normal_slow(int layer, double z);
  static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

  std::array<uint64_t, 4> s_{};
};

}  // namespace rig::sim
