#include <gtest/gtest.h>

#include "rig/calib/dwell_fit.h"

using namespace rig;

// GIVEN velocities that follow C + Y2 t + Y1 t^2/2 exactly
// THEN the fit returns the coefficients, zero residual
TEST(DwellFit, RecoversQuadratic) {
  QuadraticFitter f(300.0);
  const Vec3 C(0.01, -0.2, 0.003), Y2(1e-4, -3e-5, 2e-6), Y1(1e-7, 2e-8, -5e-9);
  for (int i = 0; i <= 60000; ++i) {
    const double t = i * 0.005;
    f.add(t, C + Y2 * t + 0.5 * Y1 * t * t);
  }
  const DwellFit r = f.solve();
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(r.axis[a].C, C[a], 1e-12);
    EXPECT_NEAR(r.axis[a].Y2, Y2[a], 1e-13);
    EXPECT_NEAR(r.axis[a].Y1, Y1[a], 1e-14);
    EXPECT_LT(r.axis[a].residual_rms,
              1e-8);  // rounding floor of the sums (real residuals are >= 1e-6)
  }
  EXPECT_EQ(r.samples, 60001);
}

// The sensitivity fitter applies the same linear map: the slope of a
// sensitivity history built as Phi * t equals Phi.
TEST(DwellFit, SensitivitySlopeIsLinearMap) {
  SensitivityFitter f(100.0);
  Mat3x21 P = Mat3x21::Random();
  for (int i = 0; i <= 1000; ++i) {
    const double t = i * 0.1;
    f.add(t, Mat3x21::Constant(0.3) + P * t + Mat3x21::Constant(1e-3) * t * t);
  }
  EXPECT_LT((f.slope_sensitivity() - P).norm(), 1e-9);
}
