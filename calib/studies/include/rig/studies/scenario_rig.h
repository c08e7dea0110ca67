// A scenario's rig and IMU noise as the plan tools see them: the nominal
// table (its axes' limits, site, geometry) and the white-noise densities of
// its 1-s-average noise figures (calib/README.md "Predicted covariance of a
// plan"). For rigcal design and the predicted-covariance tests.
#pragma once

#include "rig/calib/noise_model.h"
#include "rig/calib/nominal_trajectory.h"
#include "rig/sim/scenario.h"

namespace rig::studies {

NominalRig scenario_nominal_rig(const sim::Scenario& s);
NoiseDensities scenario_noise_densities(const sim::Scenario& s);

}  // namespace rig::studies
