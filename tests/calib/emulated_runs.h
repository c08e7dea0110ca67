// Emulated runs for the calib tests: a scenario emulated in memory, the
// paper scenario shortened for test time, and the solver issue's tolerance
// on the core terms for noise-free runs.
#pragma once

#include "rig/sim/record.h"
#include "rig/sim/scenario.h"
#include "test_util.h"

namespace rig::test {

inline rig::Run emulate(const sim::Scenario& s, uint64_t seed) {
  sim::MemoryRunSink sink(static_cast<size_t>(sim::expected_imu_samples(s)));
  sim::simulate(s, seed, sink);
  return std::move(sink.run);
}

/// Turns fast enough for the lever arms and tGA to act: 200 Hz, 20-s
/// windows, rotations at 10 deg/s and 10 deg/s^2, position moves at up to
/// 20 deg/s per axis.
inline void turn_fast(sim::Scenario& s) {
  s.imu_rate_hz = 200;
  s.timing.align_s = s.timing.dwell_s = 20;
  s.timing.rate_radps = 10 * kDeg;
  s.timing.accel_radps2 = 10 * kDeg;
  for (auto& a : s.axes) {
    a.max_rate_radps = 20 * kDeg;
    a.max_accel_radps2 = 10 * kDeg;
  }
}

/// The paper scenario at 50 Hz with 60-s alignment and dwell windows.
inline sim::Scenario short_paper() {
  sim::Scenario s = sim::paper_scenario();
  s.timing.align_s = 60;
  s.timing.dwell_s = 60;
  s.imu_rate_hz = 50;
  return s;
}

}  // namespace rig::test
