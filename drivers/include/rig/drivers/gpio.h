// GPIO lines of the rig: e-stop and door-interlock inputs, read as levels
// every control cycle (never trusted to edges alone), and a "rig ready"
// output. Backends: libgpiod 1.6 (`gpiochip0:estop=17,interlock=18,ready=20`),
// emulated (tests, `emulated`), none (`none`: e-stop never asserted,
// interlock always closed).
#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <string_view>

#include "rig/drivers/transport_spec.h"

namespace rig::drivers {

class GpioLines {
 public:
  virtual ~GpioLines() = default;
  /// Current level: true = e-stop pressed. Unwired: false.
  virtual bool estop_asserted() = 0;
  /// Current level: true = interlock closed (safe). Unwired: true.
  virtual bool interlock_closed() = 0;
  /// Drives the "rig ready" output (no-op when unwired).
  virtual void set_ready(bool ready) = 0;
  virtual std::string describe() const = 0;
};

/// Lines a test drives. Thread-safe.
class EmulatedGpio final : public GpioLines {
 public:
  bool estop_asserted() override { return estop_.load(); }
  bool interlock_closed() override { return interlock_.load(); }
  void set_ready(bool r) override { ready_.store(r); }
  std::string describe() const override { return "emulated"; }

  void set_estop(bool asserted) { estop_.store(asserted); }
  void set_interlock(bool closed) { interlock_.store(closed); }
  bool ready() const { return ready_.load(); }

 private:
  std::atomic<bool> estop_{false}, interlock_{true}, ready_{false};
};

/// Opens GPIO from its spec string. Throws InputError for a bad string and
/// DriverError for a missing chip or a line that cannot be requested.
std::unique_ptr<GpioLines> open_gpio(std::string_view spec);
std::unique_ptr<GpioLines> open_gpio(const GpioSpec& spec);

}  // namespace rig::drivers
