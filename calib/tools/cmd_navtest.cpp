// rigcal navtest [CALIB.json ...] [--scenario paper|FILE] [--hours 24] [-o DIR]:
// the scenario's IMU resting at the table's zero position, compensated with
// each calibration (and with none, and with the truth), aligned, then
// navigated as a free inertial system. Maximum attitude and horizontal
// velocity errors per case, navtest.json, decimated series and figures.
// All cases see the same noise (the same seed), split over the cores.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "commands.h"
#include "figures.h"
#include "paper_reference.h"
#include "rig/sim/record.h"
#include "rig/sim/scenario.h"
#include "rig/sim/static_imu.h"
#include "rig/studies/navtest.h"
#include "study_util.h"

namespace rig::rigcal {
namespace {

struct NavtestArgs {
  std::vector<std::string> calibrations;
  std::string scenario = "paper";
  std::string output = ".";
  double hours = 24.0;
  double align_s = 0;  ///< 0: the scenario's alignment time
  uint64_t seed = 1;
  int jobs = 0;
  bool no_figures = false;
  bool quiet = false;
};

struct Case {
  std::string name;
  Compensator comp;
  std::unique_ptr<StaticNavTest> test;
};

void write_series(const std::filesystem::path& file, const StaticNavTest& t) {
  std::ofstream out(file);
  out.precision(8);
  out << "t_h,att_x_arcsec,att_y_arcsec,att_z_arcmin,vE_mps,vN_mps,vU_mps\n";
  for (const auto& p : t.series())
    out << p.t_s / 3600.0 << ',' << p.phi_n.x() / kArcsec << ',' << p.phi_n.y() / kArcsec << ','
        << p.phi_n.z() / kArcmin << ',' << p.v_n.x() << ',' << p.v_n.y() << ',' << p.v_n.z()
        << '\n';
  if (!out.flush()) throw InputError("cannot write " + file.string());
}

void write_figures(const std::filesystem::path& dir, const std::vector<Case>& cases, double hours) {
  Figure att;
  att.title = "Static navigation, " + col(hours, 0, 1) + " h: attitude error per calibration";
  att.width_px = 1400;
  att.height_px = 1100;
  Figure vel = att;
  vel.title = "Static navigation, " + col(hours, 0, 1) + " h: velocity error per calibration";
  const char* att_name[] = {"about x (East)", "about y (North)", "about z (Up, heading)"};
  const char* att_unit[] = {"arcsec", "arcsec", "arcmin"};
  const char* vel_name[] = {"East", "North", "horizontal speed"};
  for (int k = 0; k < 3; ++k) {
    Panel pa, pv;
    pa.title = std::string("attitude error ") + att_name[k];
    pa.xlabel = pv.xlabel = "time (h)";
    pa.ylabel = att_unit[k];
    pv.title = std::string("velocity error, ") + vel_name[k];
    pv.ylabel = "m/s";
    for (const Case& c : cases) {
      Series a, v;
      a.title = v.title = c.name;
      for (const auto& p : c.test->series()) {
        a.x.push_back(p.t_s / 3600.0);
        a.y.push_back(p.phi_n[k] / (k == 2 ? kArcmin : kArcsec));
        v.x.push_back(p.t_s / 3600.0);
        v.y.push_back(k == 2 ? std::hypot(p.v_n.x(), p.v_n.y()) : p.v_n[k]);
      }
      pa.series.push_back(std::move(a));
      pv.series.push_back(std::move(v));
    }
    att.panels.push_back(std::move(pa));
    vel.panels.push_back(std::move(pv));
  }
  write_figure(dir / "navtest_attitude.png", att);
  write_figure(dir / "navtest_velocity.png", vel);
}

int cmd_navtest(const NavtestArgs& a) {
  const StudySetup setup = prepare_study(a.scenario, a.output, !a.no_figures);
  const rig::sim::Scenario& s = setup.scenario;
  const auto& dir = setup.dir;
  std::vector<Case> cases;
  cases.push_back(Case{"none", Compensator(), nullptr});
  cases.push_back(Case{"truth", Compensator(s.errors), nullptr});
  std::set<std::string> names{"none", "truth"};
  for (const auto& f : a.calibrations) {
    const Calibration c = read_calibration(f);
    if (c.forced)
      std::fprintf(stderr, "rigcal: warning: %s was written with --force (%s)\n", f.c_str(),
                   c.reason.c_str());
    const std::string stem = std::filesystem::path(f).stem().string();
    if (!names.insert(stem).second)
      throw InputError(f + ": case name \"" + stem +
                       "\" is taken (none, truth and each file's stem must differ); rename it");
    cases.push_back(Case{stem, Compensator(c.parameters), nullptr});
  }
  rig::sim::StaticImu probe(s, a.seed);
  NavTestConfig cfg;
  cfg.site = probe.site();
  cfg.C_bn_true = probe.C_bn_true();
  cfg.align_s = a.align_s > 0 ? a.align_s : s.timing.align_s;
  for (Case& c : cases) c.test = std::make_unique<StaticNavTest>(cfg, c.comp);

  const auto n_samples =
      static_cast<int64_t>(std::llround((cfg.align_s + a.hours * 3600.0) * s.imu_rate_hz));
  int jobs = a.jobs > 0 ? a.jobs : static_cast<int>(std::thread::hardware_concurrency());
  jobs = std::clamp(jobs, 1, static_cast<int>(cases.size()));
  ProgressBar bar(!a.quiet, "navtest");
  const auto t0 = std::chrono::steady_clock::now();
  // Worker j takes cases j, j + jobs, ...; each regenerates the same stream.
  auto worker = [&](int j) {
    rig::sim::StaticImu imu(s, a.seed);
    std::vector<StaticNavTest*> mine;
    for (size_t k = static_cast<size_t>(j); k < cases.size(); k += static_cast<size_t>(jobs))
      mine.push_back(cases[k].test.get());
    const int64_t tick = std::max<int64_t>(1, n_samples / 100);
    for (int64_t i = 0; i < n_samples; ++i) {
      const ImuSample smp = imu.next();
      for (StaticNavTest* t : mine) t->add(smp);
      if (j == 0 && (i + 1) % tick == 0)
        bar.update(static_cast<int>((i + 1) / tick), static_cast<int>(n_samples / tick));
    }
  };
  std::vector<std::thread> pool;
  for (int j = 1; j < jobs; ++j) pool.emplace_back(worker, j);
  worker(0);
  for (auto& t : pool) t.join();
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::printf("static navigation, %.3g h after %.0f s alignment, %.0f Hz, %s (seed %llu)\n",
              a.hours, cfg.align_s, s.imu_rate_hz, s.name.c_str(),
              static_cast<unsigned long long>(a.seed));
  std::printf("%s\n", noise_line(s).c_str());
  std::printf("%-16s %12s %12s %12s %12s\n", "case", "att_x\"max", "att_y\"max", "att_z'max",
              "vel max m/s");
  nlohmann::json j;
  j["cases"] = nlohmann::json::object();
  for (const Case& c : cases) {
    const NavTestMax& m = c.test->max();
    std::printf("%-16s %s %s %s %s\n", c.name.c_str(), col(m.att_x_rad / kArcsec, 12, 3).c_str(),
                col(m.att_y_rad / kArcsec, 12, 3).c_str(),
                col(m.att_z_rad / kArcmin, 12, 3).c_str(), col(m.vel_h_mps, 12, 4).c_str());
    j["cases"][c.name] = {{"att_x_max_arcsec", m.att_x_rad / kArcsec},
                          {"att_y_max_arcsec", m.att_y_rad / kArcsec},
                          {"att_z_max_arcmin", m.att_z_rad / kArcmin},
                          {"vel_max_mps", m.vel_h_mps}};
    write_series(dir / ("navtest_" + c.name + ".csv"), *c.test);
  }
  // Every case sees the same noise: the difference from the truth case is
  // what the calibration itself adds (maxima over the 10-s series points).
  const Case& truth = cases[1];
  nlohmann::json jd;
  jd["reference"] = "truth";
  jd["cases"] = nlohmann::json::object();
  std::printf("\ncalibration-induced (this case minus the truth case, same noise):\n");
  std::printf("%-16s %12s %12s %12s %12s\n", "case", "d_att_x\"", "d_att_y\"", "d_att_z'",
              "d_vel m/s");
  for (const Case& c : cases) {
    if (&c == &truth) continue;
    const auto& ps = c.test->series();
    const auto& pt = truth.test->series();
    Vec3 dphi_max = Vec3::Zero();
    double dv_max = 0;
    for (size_t k = 0; k < std::min(ps.size(), pt.size()); ++k) {
      dphi_max = dphi_max.cwiseMax((ps[k].phi_n - pt[k].phi_n).cwiseAbs());
      dv_max = std::max(dv_max, (ps[k].v_n - pt[k].v_n).head<2>().norm());
    }
    std::printf("%-16s %s %s %s %s\n", c.name.c_str(), col(dphi_max.x() / kArcsec, 12, 3).c_str(),
                col(dphi_max.y() / kArcsec, 12, 3).c_str(),
                col(dphi_max.z() / kArcmin, 12, 3).c_str(), col(dv_max, 12, 4).c_str());
    jd["cases"][c.name] = {{"att_x_max_arcsec", dphi_max.x() / kArcsec},
                           {"att_y_max_arcsec", dphi_max.y() / kArcsec},
                           {"att_z_max_arcmin", dphi_max.z() / kArcmin},
                           {"vel_max_mps", dv_max}};
  }
  write_json(dir / "navtest_vs_truth.json", jd);
  if (a.scenario == "paper")
    std::printf("paper (24 h): systematic %.0f\" %.1f' %.1f m/s; separated %.0f\" %.1f' %.1f m/s\n",
                paper::kNavSystematic.att_xy_max_arcsec, paper::kNavSystematic.att_z_max_arcmin,
                paper::kNavSystematic.vel_max_mps, paper::kNavSeparated.att_xy_max_arcsec,
                paper::kNavSeparated.att_z_max_arcmin, paper::kNavSeparated.vel_max_mps);
  std::printf("%.2f s for %zu case(s) on %d thread(s): %.2f s per calibration\n", secs,
              cases.size(), jobs, secs / static_cast<double>(cases.size()));
  write_json(dir / "navtest.json", j);
  if (!a.no_figures) write_figures(dir, cases, a.hours);
  return kExitOk;
}

}  // namespace

Command add_navtest_command(CLI::App& app) {
  auto a = std::make_shared<NavtestArgs>();
  auto* c = app.add_subcommand(
      "navtest", "navigate a resting IMU for hours with each calibration; max errors");
  c->add_option("calibrations", a->calibrations, "rig-calibration/1 files")
      ->check(CLI::ExistingFile);
  c->add_option("--scenario", a->scenario, "paper or a scenario file (TOML)");
  c->add_option("--hours", a->hours, "navigation time (h)")->check(CLI::Range(0.01, 240.0));
  c->add_option("--align-s", a->align_s, "alignment window (s; default: the scenario's)")
      ->check(CLI::NonNegativeNumber);
  c->add_option("--seed", a->seed, "random seed of the IMU noise");
  c->add_option("--jobs", a->jobs, "threads (0: one per core)")->check(CLI::Range(0, 256));
  c->add_option("-o,--output", a->output, "output directory");
  c->add_flag("--no-figures", a->no_figures, "skip the PNG figures");
  c->add_flag("-q,--quiet", a->quiet, "no progress on stderr");
  return [c, a]() -> int { return *c ? cmd_navtest(*a) : -1; };
}

}  // namespace rig::rigcal
