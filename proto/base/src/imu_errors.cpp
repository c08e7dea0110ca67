// The error model's parameter names; see imu_errors.h.
#include "rig/base/imu_errors.h"

namespace rig {

std::optional<int> param_index(std::string_view name) {
  for (int i = 0; i < kNumParams; ++i)
    if (kParamNames[i] == name) return i;
  return std::nullopt;
}

}  // namespace rig
