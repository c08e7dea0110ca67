// Small helpers shared by the study commands (montecarlo, compare,
// navtest): output directory, progress bar, engineering-unit columns.
#pragma once

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "figures.h"
#include "rig/base/imu_errors.h"
#include "rig/proto/run_format.h"
#include "rig/sim/scenario.h"

namespace rig::rigcal {

/// Creates `dir` (and parents); InputError when it cannot.
inline std::filesystem::path ensure_output_dir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir))
    throw InputError("-o " + dir + ": cannot create the output directory (" + ec.message() + ")");
  return dir;
}

/// Writes `j` as indented JSON to `file`; InputError when it cannot.
inline void write_json(const std::filesystem::path& file, const nlohmann::json& j) {
  std::ofstream out(file);
  out << j.dump(2) << '\n';
  if (!out.flush()) throw InputError("cannot write " + file.string());
}

/// The start every study command shares: the scenario loaded and checked,
/// the output directory made, gnuplot found unless figures are off.
struct StudySetup {
  sim::Scenario scenario;
  std::filesystem::path dir;
};
inline StudySetup prepare_study(const std::string& scenario, const std::string& output,
                                bool figures) {
  StudySetup st{sim::load_scenario(scenario), ensure_output_dir(output)};
  sim::validate(st.scenario, scenario);
  if (figures && !gnuplot_available())
    throw std::runtime_error(
        "gnuplot not found on PATH; install it (apt-get install gnuplot-nox) or pass --no-figures");
  return st;
}

/// One line stating the white noise the study runs with, in the 1-s-average
/// convention, and how the scenario gave it.
inline std::string noise_line(const sim::Scenario& s) {
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "white noise: %.4g ug, %.4g deg/h as the 1-sigma of the 1-s average (scenario "
                "given as %s)",
                s.noise.accel_sigma_1s_mps2 / kMicroG, s.noise.gyro_sigma_1s_radps / kDegPerHour,
                std::string(sim::noise_convention_name(s.noise_convention)).c_str());
  return buf;
}

/// "[#####.....]  37/100  12.3 s" on stderr, redrawn in place.
class ProgressBar {
 public:
  explicit ProgressBar(bool enabled, std::string label)
      : enabled_(enabled), label_(std::move(label)), t0_(std::chrono::steady_clock::now()) {}
  void update(int done, int total) {
    if (!enabled_ || total <= 0 || done == last_) return;
    last_ = done;
    constexpr int kWidth = 40;
    const int fill = done * kWidth / total;
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    std::string bar(static_cast<size_t>(fill), '#');
    bar.append(static_cast<size_t>(kWidth - fill), '.');
    std::fprintf(stderr, "\r%s [%s] %d/%d  %.1f s", label_.c_str(), bar.c_str(), done, total, t);
    if (done >= total) std::fputc('\n', stderr);
    std::fflush(stderr);
  }

 private:
  bool enabled_;
  int last_ = -1;
  std::string label_;
  std::chrono::steady_clock::time_point t0_;
};

/// Parameter i of SI vector v in its engineering unit.
inline double eng(const ParamVec& v, int i) {
  return v[i] / param_unit_si(i);
}

/// "%10.4f" or "-" for NaN, into a fixed-width column.
inline std::string col(double x, int width = 10, int prec = 4) {
  char buf[64];
  if (std::isnan(x))
    std::snprintf(buf, sizeof buf, "%*s", width, "-");
  else
    std::snprintf(buf, sizeof buf, "%*.*f", width, prec, x);
  return buf;
}

}  // namespace rig::rigcal
