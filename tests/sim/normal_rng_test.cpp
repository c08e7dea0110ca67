// The emulator's normal generator: its moments, its tails (the ziggurat's
// base strip and tail are the easy places to get wrong), its distribution
// function, and that a seed fixes the stream.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "rig/sim/normal_rng.h"

namespace rig::sim {
namespace {

double normal_cdf(double x) {
  return 0.5 * std::erfc(-x / std::sqrt(2.0));
}

TEST(NormalRng, FourMomentsMatchTheStandardNormal) {
  // GIVEN 4 million deviates WHEN their moments are taken THEN mean 0,
  // variance 1, skewness 0 and kurtosis 3 within 5 standard errors
  NormalRng rng(7);
  constexpr int n = 4'000'000;
  double s1 = 0, s2 = 0, s3 = 0, s4 = 0;
  for (int i = 0; i < n; ++i) {
    const double z = rng.normal();
    s1 += z;
    s2 += z * z;
    s3 += z * z * z;
    s4 += z * z * z * z;
  }
  const double se = 1.0 / std::sqrt(static_cast<double>(n));
  EXPECT_NEAR(s1 / n, 0.0, 5 * se);
  EXPECT_NEAR(s2 / n, 1.0, 5 * std::sqrt(2.0) * se);
  EXPECT_NEAR(s3 / n, 0.0, 5 * std::sqrt(15.0) * se);
  EXPECT_NEAR(s4 / n, 3.0, 5 * std::sqrt(96.0) * se);
}

TEST(NormalRng, TailProbabilitiesMatchBeyondTheBaseStrip) {
  // GIVEN 20 million deviates WHEN counting |z| beyond 2, 3, 3.654 (the
  // ziggurat's base edge) and 4.5 THEN each count is within 5 sigma of
  // its binomial expectation, and both signs are equally likely
  NormalRng rng(11);
  constexpr int n = 20'000'000;
  const std::vector<double> edges = {2.0, 3.0, 3.6541528853610088, 4.5};
  std::vector<int> count(edges.size(), 0);
  int pos_tail = 0, neg_tail = 0;
  for (int i = 0; i < n; ++i) {
    const double z = rng.normal();
    for (size_t k = 0; k < edges.size(); ++k) count[k] += std::abs(z) > edges[k];
    pos_tail += z > 3.0;
    neg_tail += z < -3.0;
  }
  for (size_t k = 0; k < edges.size(); ++k) {
    const double p = 2.0 * (1.0 - normal_cdf(edges[k]));
    const double mean = n * p, sd = std::sqrt(n * p * (1 - p));
    EXPECT_NEAR(count[k], mean, 5 * sd + 1) << "|z| > " << edges[k];
  }
  EXPECT_NEAR(pos_tail, neg_tail, 5 * std::sqrt(pos_tail + neg_tail));
}

TEST(NormalRng, DistributionFunctionPassesKolmogorovSmirnov) {
  // GIVEN 200000 sorted deviates WHEN compared with Phi(x) THEN the
  // Kolmogorov-Smirnov distance is below the 0.1 % critical value
  NormalRng rng(3);
  std::vector<double> z(200'000);
  for (auto& v : z) v = rng.normal();
  std::sort(z.begin(), z.end());
  double d = 0;
  const double n = static_cast<double>(z.size());
  for (size_t i = 0; i < z.size(); ++i) {
    const double F = normal_cdf(z[i]);
    d = std::max({d, std::abs(F - i / n), std::abs((i + 1) / n - F)});
  }
  EXPECT_LT(d, 1.95 / std::sqrt(n));
}

TEST(NormalRng, ASeedFixesTheStreamAndSeedsDiffer) {
  NormalRng a(42), b(42), c(43);
  int differ = 0;
  for (int i = 0; i < 1000; ++i) {
    const double x = a.normal();
    EXPECT_EQ(x, b.normal());
    differ += x != c.normal();
  }
  EXPECT_EQ(differ, 1000);
}

TEST(NormalRng, UniformStaysInsideTheOpenInterval) {
  NormalRng rng(5);
  double lo = 1, hi = 0, sum = 0;
  for (int i = 0; i < 1'000'000; ++i) {
    const double u = rng.uniform_open();
    lo = std::min(lo, u);
    hi = std::max(hi, u);
    sum += u;
  }
  EXPECT_GT(lo, 0.0);
  EXPECT_LT(hi, 1.0);
  EXPECT_NEAR(sum / 1e6, 0.5, 5 * std::sqrt(1.0 / 12 / 1e6));
}

}  // namespace
}  // namespace rig::sim
