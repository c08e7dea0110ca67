// Ziggurat tables and the slow paths; see normal_rng.h.
#include "rig/sim/normal_rng.h"

#include <limits>

namespace rig::sim {

namespace {
// Right edge of the base strip and the common layer area for 256 layers of
// f(x) = exp(-x^2/2) (Marsaglia & Tsang 2000).
constexpr double kR = 3.6541528853610088;
constexpr double kV = 4.92867323399e-3;

double f(double x) {
  return std::exp(-0.5 * x * x);
}

uint64_t splitmix64(uint64_t& state) {
  uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
}  // namespace

NormalRng::NormalRng(uint64_t seed) {
  uint64_t sm = seed;
  for (auto& w : s_) w = splitmix64(sm);
}

const NormalRng::Tables& NormalRng::tables() {
  static const Tables t = [] {
    Tables t{};
    // Layer i spans heights [f(x[i]), f(x[i+1])] and widths [0, x[i]], each
    // of area kV; layer 0 is the base strip [0, x[0]] x [0, f(r)] of the same
    // area, standing for the rectangle [0, r] x [0, f(r)] plus the tail.
    t.x[0] = kV / f(kR);
    t.x[1] = kR;
    for (int i = 2; i < kLayers; ++i)
      t.x[i] = std::sqrt(-2.0 * std::log(kV / t.x[i - 1] + f(t.x[i - 1])));
    t.x[kLayers] = 0.0;
    for (int i = 0; i <= kLayers; ++i) t.f[i] = f(t.x[i]);
    return t;
  }();
  return t;
}

double NormalRng::normal_slow(int layer, double z) {
  if (layer == 0) {
    // Tail beyond r (Marsaglia 1964): exponential proposals.
    double a, b;
    do {
      a = -std::log(uniform_open()) / kR;
      b = -std::log(uniform_open());
    } while (2.0 * b < a * a);
    return z < 0 ? -(kR + a) : kR + a;
  }
  // Wedge: accept when a uniform height in the layer lies under the curve.
  const Tables& t = tables();
  const double y = t.f[layer] + uniform_open() * (t.f[layer + 1] - t.f[layer]);
  return y < f(z) ? z : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace rig::sim
