// Figures of a recorded run; see run_figures.h.
#include "rig/calib/run_figures.h"

#include <algorithm>

#include "rig/base/units.h"
#include "rig/calib/navigator.h"
#include "rig/calib/step_observation.h"
#include "rig/calib/systematic_solver.h"

namespace rig::calib {

Figure dwell_fit_figure(const Run& run, const Compensator& comp, const std::string& title,
                        double period_s) {
  const std::vector<StepObservation> obs = observe_steps(run, comp, StepOptions{});
  Figure fig;
  fig.title = title;
  fig.columns = 4;
  fig.width_px = 1800;
  fig.height_px = 1400;
  static const char* const kAxis[] = {"E", "N", "U"};
  const double t_first = first_prev_t(run);
  auto prev_t = [&](size_t i) { return i == 0 ? t_first : run.imu[i - 1].t_s; };
  for (size_t k = 0; k < obs.size() && k < run.steps.size(); ++k) {
    const StepWindow& w = run.steps[k];
    const SampleRange ra = samples_inside(run.imu, t_first, w.align_start_s, w.rotate_start_s);
    const SampleRange rd = samples_inside(run.imu, t_first, w.rotate_end_s, w.dwell_end_s);
    NavigatorConfig cfg;
    cfg.site = run.info.site;
    Navigator nav(cfg);
    nav.start(obs[k].alignment.C_bn);
    Panel p;
    p.title = "step " + std::to_string(w.step);
    p.xlabel = "time in dwell (s)";
    p.ylabel = "velocity error (mm/s)";
    Series v[3], f[3];
    for (int ax = 0; ax < 3; ++ax) {
      v[ax].title = std::string("v") + kAxis[ax];
      v[ax].style = SeriesStyle::points;
      f[ax].title = k == 0 ? std::string("fit ") + kAxis[ax] : "";
      f[ax].style = SeriesStyle::dashed;
    }
    double next = 0.0;
    for (size_t i = std::min(ra.end, rd.begin); i < rd.end; ++i) {
      const ImuSample& s = run.imu[i];
      const double dt = s.t_s - prev_t(i);
      nav.update(comp.dtheta(s.dtheta_b, dt), comp.dv(s.dv_b, dt), dt);
      const double t = s.t_s - w.rotate_end_s;
      if (i < rd.begin || t < next) continue;
      for (int ax = 0; ax < 3; ++ax) {
        const AxisFit& a = obs[k].fit.axis[ax];
        v[ax].x.push_back(t);
        v[ax].y.push_back(1e3 * nav.v_n()[ax]);
        f[ax].x.push_back(t);
        f[ax].y.push_back(1e3 * (a.C + a.Y2 * t + 0.5 * a.Y1 * t * t));
      }
      next += period_s;
    }
    for (int ax = 0; ax < 3; ++ax) {
      p.series.push_back(std::move(v[ax]));
      p.series.push_back(std::move(f[ax]));
    }
    fig.panels.push_back(std::move(p));
  }
  return fig;
}

Figure table_angles_figure(const Run& run, const std::string& title, size_t max_points) {
  Figure fig;
  fig.title = title;
  fig.width_px = 1400;
  fig.height_px = 600;
  Panel p;
  p.title = "reported turntable angles (table.csv)";
  p.xlabel = "sensor time (s)";
  p.ylabel = "angle (deg)";
  static const char* const kNames[] = {"outer", "middle", "inner"};
  const size_t stride = std::max<size_t>(1, (run.table.size() + max_points - 1) / max_points);
  for (int ax = 0; ax < 3; ++ax) {
    Series s;
    s.title = kNames[ax];
    for (size_t i = 0; i < run.table.size(); i += stride) {
      s.x.push_back(run.table[i].t_s);
      s.y.push_back(run.table[i].angle_rad[ax] / kDeg);
    }
    p.series.push_back(std::move(s));
  }
  fig.panels.push_back(std::move(p));
  return fig;
}

}  // namespace rig::calib
