#include "rig/studies/scenario_rig.h"

#include "rig/calib/cramer_rao.h"
#include "rig/sim/scenario.h"

namespace rig::studies {

NominalRig scenario_nominal_rig(const sim::Scenario& s) {
  NominalRig rig;
  rig.info = sim::run_info(s);
  for (int a = 0; a < base::kNumAxes; ++a)
    rig.axes[a] =
        NominalAxis{s.axes[a].max_rate_radps, s.axes[a].max_accel_radps2, s.axes[a].soft_limited};
  return rig;
}

NoiseDensities scenario_noise_densities(const sim::Scenario& s) {
  return one_second_average_densities(s.noise.accel_sigma_1s_mps2, s.noise.gyro_sigma_1s_radps);
}

}  // namespace rig::studies
