// Whether an IMU sample still turns, judged in the IMU's own data: its
// angular rate against the rates of the samples the plan holds at rest.
//
// The sequencer learns that the table stopped from turntable polls (wall
// time) but stamps windows in sensor time; when the IMU stream lags the
// polls (a busy bus; an emulator at 100x with its samples batched) the last
// samples of a turn arrive after the poll that said "in position". This is
// how the sequencer tells: a sample turns when its rate exceeds the mean
// rate at rest by more than kSigmas of its scatter, and at least by the
// floor (the earth rate's components change with the attitude; the norm
// does not, so the norm is what is compared).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace rig::daemon {

class RestLevel {
 public:
  static constexpr double kSigmas = 8.0;
  /// rad/s: 0.006 deg/s, about a sample of the last deceleration at 10 deg/s^2.
  static constexpr double kFloorRadps = 1e-4;
  /// Samples at rest before the level is used.
  static constexpr uint64_t kMinSamples = 50;

  void reset() { *this = RestLevel{}; }
  /// A sample of a window the plan holds at rest (Welford's update).
  void add_rest(double rate_radps) {
    ++n_;
    const double d = rate_radps - mean_;
    mean_ += d / static_cast<double>(n_);
    m2_ += d * (rate_radps - mean_);
  }
  bool ready() const { return n_ >= kMinSamples; }
  /// Rate above which a sample turns (inf until ready()).
  double threshold_radps() const {
    if (!ready()) return INFINITY;
    const double sd = std::sqrt(std::max(0.0, m2_ / static_cast<double>(n_ - 1)));
    return mean_ + std::max(kSigmas * sd, kFloorRadps);
  }
  bool turning(double rate_radps) const { return rate_radps > threshold_radps(); }

 private:
  uint64_t n_ = 0;
  double mean_ = 0, m2_ = 0;
};

}  // namespace rig::daemon
