// Static navigation test; see navtest.h.
#include "rig/studies/navtest.h"

#include <algorithm>
#include <cmath>

#include "rig/calib/alignment.h"
#include "rig/calib/navigator.h"

namespace rig {

struct StaticNavTest::Impl {
  NavTestConfig cfg;
  Compensator comp;
  Navigator nav;
  std::vector<ImuSample> window;  ///< the alignment window (measured)
  double first_prev_t = 0, last_t = 0, nav_start_t = 0;
  double next_eval_t = 0, next_record_t = 0;
  bool have_first = false, navigating = false;
  Mat3 aligned = Mat3::Identity();
  NavTestMax max;
  std::vector<NavTestPoint> series;

  Impl(const NavTestConfig& c, const Compensator& k) : cfg(c), comp(k), nav(nav_config(c)) {}

  static NavigatorConfig nav_config(const NavTestConfig& c) {
    NavigatorConfig n;
    n.site = c.site;
    n.position = PositionMode::free;
    return n;
  }

  void start() {
    const AlignmentResult a =
        align_static(window, first_prev_t, comp, cfg.site, cfg.fine_alignment);
    aligned = a.C_bn;
    nav.start(a.C_bn);
    navigating = true;
    nav_start_t = last_t;
    next_eval_t = 0.0;
    next_record_t = 0.0;
    window = {};
    evaluate(0.0);
  }

  void evaluate(double t) {
    const Vec3 phi = attitude_error_n(nav.C_bn(), cfg.C_bn_true);
    const Vec3& v = nav.v_n();
    max.att_x_rad = std::max(max.att_x_rad, std::abs(phi.x()));
    max.att_y_rad = std::max(max.att_y_rad, std::abs(phi.y()));
    max.att_z_rad = std::max(max.att_z_rad, std::abs(phi.z()));
    max.vel_h_mps = std::max(max.vel_h_mps, std::hypot(v.x(), v.y()));
    if (t >= next_record_t - 1e-9) {
      series.push_back(NavTestPoint{t, phi, v});
      next_record_t += cfg.record_period_s;
    }
    next_eval_t += cfg.eval_period_s;
  }

  void add(const ImuSample& s) {
    if (!have_first) {
      // The first interval is taken as long as the second (set below).
      have_first = true;
      first_prev_t = s.t_s;
      last_t = s.t_s;
      window.push_back(s);
      return;
    }
    if (!navigating) {
      if (window.size() == 1) first_prev_t = window[0].t_s - (s.t_s - window[0].t_s);
      window.push_back(s);
      last_t = s.t_s;
      if (s.t_s - first_prev_t >= cfg.align_s - 1e-9) start();
      return;
    }
    const double dt = s.t_s - last_t;
    last_t = s.t_s;
    nav.update(comp.dtheta(s.dtheta_b, dt), comp.dv(s.dv_b, dt), dt);
    const double t = s.t_s - nav_start_t;
    if (t >= next_eval_t - 1e-9) evaluate(t);
  }
};

StaticNavTest::StaticNavTest(const NavTestConfig& cfg, const Compensator& comp)
    : impl_(std::make_unique<Impl>(cfg, comp)) {
  if (!(cfg.align_s > 0) || !(cfg.eval_period_s > 0) || !(cfg.record_period_s > 0))
    throw InputError("navigation test: alignment, evaluation and record periods must be > 0 s");
}
StaticNavTest::~StaticNavTest() = default;
StaticNavTest::StaticNavTest(StaticNavTest&&) noexcept = default;
StaticNavTest& StaticNavTest::operator=(StaticNavTest&&) noexcept = default;

void StaticNavTest::add(const ImuSample& s) {
  impl_->add(s);
}
bool StaticNavTest::navigating() const {
  return impl_->navigating;
}
double StaticNavTest::navigated_s() const {
  return impl_->navigating ? impl_->last_t - impl_->nav_start_t : 0.0;
}
const NavTestMax& StaticNavTest::max() const {
  return impl_->max;
}
const std::vector<NavTestPoint>& StaticNavTest::series() const {
  return impl_->series;
}
const Mat3& StaticNavTest::aligned_C_bn() const {
  return impl_->aligned;
}

}  // namespace rig
