// The paper's published figures (Ren et al. 2019; tests/data/paper-results.json),
// in SI, for printing beside ours. NaN where the paper gives none.
#pragma once

#include <cmath>

#include "rig/base/imu_errors.h"
#include "rig/base/units.h"

namespace rig::rigcal::paper {

namespace detail {
/// From the paper's engineering units: ppm, arcmin (misalignments), ug, deg/h.
inline ParamVec from_paper_units(const double (&v)[kNumParams]) {
  ParamVec k;
  for (int i = 0; i < kNumParams; ++i) {
    const double u = param_kind(i) == ParamKind::misalignment ? kArcmin : param_unit_si(i);
    k[i] = v[i] * u;
  }
  return k;
}
}  // namespace detail

/// Table 2, calibration error of the systematic method (one run).
inline ParamVec table2_systematic() {
  constexpr double v[kNumParams] = {-0.065,  -0.0547, 0.065,  0.0026,  0.0,     0.0085,  -6.5207,
                                    -7.3282, -1.8958, 0.6997, 0.5981,  -0.5748, -0.0008, -0.0003,
                                    0.0041,  -0.0121, 0.0003, -0.0053, -0.0039, 0.0019,  0.0022};
  return detail::from_paper_units(v);
}
/// Table 2, calibration error of the separated method (one run).
inline ParamVec table2_separated() {
  constexpr double v[kNumParams] = {4.1787,  2.5267,  -5.8407, 0.0143, 0.0039,  0.0038, -1.9437,
                                    -1.9412, -0.6687, -2.7083, 6.9736, -3.2387, 0.0171, -0.0203,
                                    -0.0072, 0.0032,  -0.0173, 0.0164, -0.0094, 0.023,  -0.0061};
  return detail::from_paper_units(v);
}
/// Table 3, RMS error of 100 Monte-Carlo runs, systematic (no misalignments given).
inline ParamVec table3_rms() {
  constexpr double v[kNumParams] = {0.2127, 0.5294, 0.2127, NAN,    NAN,    NAN,    3.5042,
                                    2.9160, 3.6443, 2.6143, 2.6200, 4.3669, NAN,    NAN,
                                    NAN,    NAN,    NAN,    NAN,    0.0039, 0.0033, 0.0032};
  return detail::from_paper_units(v);
}

/// 24-h static navigation after calibration (paper, Section 5).
struct NavFigures {
  double att_xy_max_arcsec, att_z_max_arcmin, vel_max_mps;
};
inline constexpr NavFigures kNavSystematic{6.0, 2.2, 0.3};
inline constexpr NavFigures kNavSeparated{23.0, 8.2, 1.5};

}  // namespace rig::rigcal::paper
