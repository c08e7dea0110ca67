// Tables for people: the 21 parameters in engineering units (ppm, arcsec,
// ug, deg/h), with sigma and, when a truth is known, the error.
#pragma once

#include <optional>
#include <string>

#include "rig/base/imu_errors.h"

namespace rig {

/// One line per parameter: name, unit, value, sigma[, truth, error, error/sigma].
std::string parameter_table(const ParamVec& value, const ParamVec& sigma,
                            const std::optional<ParamVec>& truth = std::nullopt);

}  // namespace rig
