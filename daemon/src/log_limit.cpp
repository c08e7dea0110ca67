#include "rig/daemon/log_limit.h"

namespace rig::daemon {

bool LogLimit::log(spdlog::level::level_enum level, const std::string& text,
                   Clock::time_point now) {
  uint64_t held = 0;
  {
    std::lock_guard lk(m_);
    if (in_window_ > 0 && now - window_start_ >= interval_) in_window_ = 0;
    if (in_window_ >= burst_) {
      ++held_;
      return false;
    }
    if (in_window_++ == 0) window_start_ = now;
    held = held_;
    held_ = 0;
  }
  if (held == 0)
    spdlog::log(level, "{}", text);
  else
    spdlog::log(level, "{} ({} similar line{} held back since the last)", text, held,
                held == 1 ? "" : "s");
  return true;
}

bool LogLimit::due(Clock::time_point now) const {
  std::lock_guard lk(m_);
  return in_window_ < burst_ || now - window_start_ >= interval_;
}

uint64_t LogLimit::held_back() const {
  std::lock_guard lk(m_);
  return held_;
}

}  // namespace rig::daemon
