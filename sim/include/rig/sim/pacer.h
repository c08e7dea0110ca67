// Paces simulated time against the wall clock: time scale 1 = real time,
// N = N times faster, 0 = as fast as possible (never sleeps).
#pragma once

#include <chrono>
#include <limits>
#include <thread>

namespace rig::sim {

class Pacer {
 public:
  using Clock = std::chrono::steady_clock;
  /// time_scale: simulated seconds per wall second (0 = unpaced).
  explicit Pacer(double time_scale = 0.0) : scale_(time_scale < 0 ? 0.0 : time_scale) {}
  /// Anchors simulated time sim_t_s (s) to the wall clock now.
  void start(double sim_t_s) {
    sim0_s_ = sim_t_s;
    wall0_ = Clock::now();
  }
  /// Wall time at which simulated time sim_t_s is due.
  Clock::time_point due(double sim_t_s) const {
    if (scale_ <= 0) return wall0_;
    return wall0_ + std::chrono::duration_cast<Clock::duration>(
                        std::chrono::duration<double>((sim_t_s - sim0_s_) / scale_));
  }
  /// Sleeps until simulated time sim_t_s is due (returns at once when unpaced).
  void wait_until(double sim_t_s) const {
    if (scale_ <= 0) return;
    std::this_thread::sleep_until(due(sim_t_s));
  }
  /// Simulated time that is due now (s); +inf when unpaced.
  double sim_now() const {
    if (scale_ <= 0) return std::numeric_limits<double>::infinity();
    return sim0_s_ + scale_ * std::chrono::duration<double>(Clock::now() - wall0_).count();
  }
  double time_scale() const { return scale_; }

 private:
  double scale_;
  double sim0_s_ = 0.0;
  Clock::time_point wall0_ = Clock::now();
};

}  // namespace rig::sim
