#include "rig/drivers/gpio.h"

#include <gpiod.hpp>

#include <optional>

#include "gpio_sim.h"
#include "rig/drivers/error.h"

namespace rig::drivers {
namespace {

class NoGpio final : public GpioLines {
 public:
  bool estop_asserted() override { return false; }
  bool interlock_closed() override { return true; }
  void set_ready(bool) override {}
  std::string describe() const override { return "none"; }
};

class LibgpiodLines final : public GpioLines {
 public:
  explicit LibgpiodLines(const GpioSpec& s) : what_(to_string(s)) {
    try {
      chip_.open(s.chip, gpiod::chip::OPEN_LOOKUP);
    } catch (const std::exception& e) {
      throw DriverError("GPIO \"" + what_ + "\": cannot open chip \"" + s.chip + "\": " + e.what() +
                        " (gpiodetect lists the chips; check permissions on /dev/gpiochip*)");
    }
    estop_ = request(s.estop, "estop", gpiod::line_request::DIRECTION_INPUT);
    interlock_ = request(s.interlock, "interlock", gpiod::line_request::DIRECTION_INPUT);
    ready_ = request(s.ready, "ready", gpiod::line_request::DIRECTION_OUTPUT);
  }
  bool estop_asserted() override { return estop_ && estop_->get_value() != 0; }
  bool interlock_closed() override { return !interlock_ || interlock_->get_value() != 0; }
  void set_ready(bool r) override {
    if (ready_) ready_->set_value(r ? 1 : 0);
  }
  std::string describe() const override { return what_; }

 private:
  std::optional<gpiod::line> request(const GpioLineSpec& l, const char* name, int direction) {
    if (!l.wired()) return std::nullopt;
    try {
      gpiod::line line = chip_.get_line(static_cast<unsigned>(l.offset));
      gpiod::line_request req;
      req.consumer = std::string("rigd-") + name;
      req.request_type = direction;
      if (l.active_low) req.flags = gpiod::line_request::FLAG_ACTIVE_LOW;
      line.request(req, 0);
      return line;
    } catch (const std::exception& e) {
      throw DriverError("GPIO \"" + what_ + "\": cannot request line " + std::to_string(l.offset) +
                        " (" + name + "): " + e.what());
    }
  }

  std::string what_;
  gpiod::chip chip_;
  std::optional<gpiod::line> estop_, interlock_, ready_;
};

}  // namespace

std::unique_ptr<GpioLines> open_gpio(const GpioSpec& spec) {
  switch (spec.kind) {
    case GpioSpec::Kind::none:
      return std::make_unique<NoGpio>();
    case GpioSpec::Kind::emulated:
      return std::make_unique<EmulatedGpio>();
    case GpioSpec::Kind::chip:
      return std::make_unique<LibgpiodLines>(spec);
    case GpioSpec::Kind::sim:
      return open_sim_gpio(spec.host, spec.port);
  }
  return std::make_unique<NoGpio>();
}

std::unique_ptr<GpioLines> open_gpio(std::string_view spec) {
  return open_gpio(parse_gpio_spec(spec));
}

}  // namespace rig::drivers
