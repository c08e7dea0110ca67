// Failures of a device or link at run time (the config was fine): a refused
// connection, a timeout, a Modbus exception. The message names the
// transport and what was being done. Bad configuration is rig::InputError.
#pragma once

#include <stdexcept>

namespace rig::drivers {

struct DriverError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace rig::drivers
