// The one error type for bad input (a file, a line, a field, an option).
#pragma once

#include <stdexcept>

namespace rig {

/// Bad input (a file, a line, a field): the message names it and the fix.
/// Tools turn it into one line on stderr and exit code 2.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace rig
