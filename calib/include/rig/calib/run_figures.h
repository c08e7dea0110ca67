// Figures of a recorded run (rig-run/1), for rigd's end-of-run report:
// each dwell's velocity error with its quadratic fit (paper Eq. 6, as the
// solver navigates it), and the turntable's reported angles over the run.
#pragma once

#include <string>

#include "rig/base/imu_errors.h"
#include "rig/calib/figures.h"
#include "rig/proto/run_format.h"

namespace rig::calib {

/// One panel per step: the velocity error v_n (E, N, U; mm/s) over the
/// dwell, navigated from the step's alignment with `comp` applied, every
/// `period_s` of sensor time, and its fit C + Y2 t + Y1 t^2 / 2.
Figure dwell_fit_figure(const Run& run, const Compensator& comp, const std::string& title,
                        double period_s = 1.0);

/// Outer, middle and inner angle (deg, as reported, unwrapped) against
/// sensor time (s), at most `max_points` per axis (evenly decimated).
Figure table_angles_figure(const Run& run, const std::string& title, size_t max_points = 4000);

}  // namespace rig::calib
