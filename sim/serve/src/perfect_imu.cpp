// The stand-in perfect IMU (serve.h), kept for tools built on SimpleTable.
#include <cmath>
#include <memory>

#include "rig/calib/rotation.h"
#include "rig/calib/run_format.h"
#include "rig/calib/units.h"
#include "rig/sim/serve/serve.h"

namespace rig::sim::serve {

ImuProducer perfect_imu_on(TableBackend& table, std::mutex& m, double latitude_rad,
                           double rate_hz) {
  struct State {
    bool first = true;
    Mat3 C_prev = Mat3::Identity();
  };
  auto st = std::make_shared<State>();
  const Vec3 w_ie_n(0.0, kEarthRateWgs84 * std::cos(latitude_rad),
                    kEarthRateWgs84 * std::sin(latitude_rad));
  const Vec3 f_n(0.0, 0.0, kStandardGravity);
  const double dt = 1.0 / rate_hz;
  return [&table, &m, st, w_ie_n, f_n, dt](double t_s) {
    std::array<double, 3> ang;
    {
      std::lock_guard lk(m);
      if (t_s > table.now_s()) table.advance_to(t_s);
      ang = table.true_angles_rad();
    }
    const Mat3 C = table_C_bn(Geometry::horizontal, 0.0, ang[0], ang[1], ang[2]);
    if (st->first) {
      st->C_prev = C;
      st->first = false;
    }
    // Table rotation over the interval (body), plus Earth rate seen in body.
    const Vec3 dth = rotvec_from_dcm(st->C_prev.transpose() * C) + C.transpose() * w_ie_n * dt;
    const Mat3 C_mid =
        quat_from_rotvec(0.5 * rotvec_from_dcm(st->C_prev.transpose() * C)).toRotationMatrix();
    const Vec3 dv = (st->C_prev * C_mid).transpose() * f_n * dt;
    st->C_prev = C;
    ImuIncrement inc;
    inc.t_s = t_s;
    for (int i = 0; i < 3; ++i) {
      inc.dtheta_rad[i] = dth[i];
      inc.dv_mps[i] = dv[i];
    }
    return inc;
  };
}

}  // namespace rig::sim::serve
