// One kind of log line that may repeat (a poll period re-evaluated every
// control cycle, a link that keeps failing): at most `burst` lines go out
// per interval (the interval starts at the first of them); the lines held
// back meanwhile are counted and the next line out says how many. What counts as a change worth a
// line is the caller's to decide (it calls only then); this only bounds the rate. Thread-safe; not
// for the per-sample path (it takes a lock).
#pragma once

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace rig::daemon {

class LogLimit {
 public:
  using Clock = std::chrono::steady_clock;
  explicit LogLimit(Clock::duration interval, int burst = 1) : interval_(interval), burst_(burst) {}

  /// Logs `text` at `level` unless `burst` lines went out in the interval
  /// up to `now`; returns whether it did.
  bool log(spdlog::level::level_enum level, const std::string& text, Clock::time_point now);
  bool log(spdlog::level::level_enum level, const std::string& text) {
    return log(level, text, Clock::now());
  }
  /// Whether a line would go out at `now`.
  bool due(Clock::time_point now) const;
  /// Lines held back since the last one out.
  uint64_t held_back() const;

 private:
  Clock::duration interval_;
  int burst_;
  mutable std::mutex m_;
  int in_window_ = 0;  ///< lines out since window_start_
  Clock::time_point window_start_{};
  uint64_t held_ = 0;
};

}  // namespace rig::daemon
