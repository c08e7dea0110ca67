// Covariance of the Y2 observations from white sensor noise (calib/README.md
// "Noise model"): the densities are estimated from the dwells' scatter, each
// step's noise influence comes from the adjoint pass of observe_step, and
// steps that share samples (a dwell that is the next step's alignment window)
// are correlated.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "rig/calib/step_observation.h"

namespace rig {

struct NoiseDensities {
  Vec3 q_gyro = Vec3::Zero();   ///< angle random walk density per axis (rad^2/s)
  Vec3 q_accel = Vec3::Zero();  ///< velocity random walk density per axis (m^2/s^3)
};

/// Pooled per-sample variance over the dwells, divided by the sample period.
NoiseDensities estimate_noise_densities(const std::vector<StepObservation>& steps);

/// Cov(Y2) (3N x 3N, (m/s^2)^2), steps in the order given.
Eigen::MatrixXd y2_noise_covariance(const std::vector<StepObservation>& steps,
                                    const NoiseDensities& q);

}  // namespace rig
