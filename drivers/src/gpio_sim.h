// Internal: the `sim:HOST:PORT` GPIO backend (rig-gpio/1 client).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "rig/drivers/gpio.h"

namespace rig::drivers {

/// Connects to the emulator's rig-gpio/1 server and waits for its first
/// state (1 s each). Throws DriverError naming the address when it is not
/// there or does not speak rig-gpio/1.
std::unique_ptr<GpioLines> open_sim_gpio(const std::string& host, uint16_t port);

}  // namespace rig::drivers
