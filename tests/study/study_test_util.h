// Helpers for the study tests: a short, low-rate scenario and running rigcal.
#pragma once

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "rig/sim/scenario.h"

namespace rig::study_test {

/// The paper scenario shortened for tests: 50 Hz, 30 s windows, 2 deg/s.
inline sim::Scenario short_scenario() {
  sim::Scenario s = sim::paper_scenario();
  s.name = "short";
  s.imu_rate_hz = 50.0;
  s.timing.align_s = 30.0;
  s.timing.dwell_s = 30.0;
  s.timing.rate_radps = 2.0 * kDeg;
  return s;
}

/// The same as a scenario file.
inline std::string short_scenario_toml() {
  return "name = \"short\"\n[imu]\nrate_hz = 50.0\n[plan]\nalign_s = 30.0\ndwell_s = 30.0\n"
         "rate_dps = 2.0\n";
}

/// A fresh directory under the temp dir.
inline std::filesystem::path fresh_dir(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / ("rig_study_" + name);
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

/// Runs `rigcal ARGS` (output to log) and returns its exit code.
inline int rigcal(const std::string& args, const std::filesystem::path& log = "/dev/null") {
  const std::string cmd =
      std::string(RIG_BIN_DIR) + "/rigcal " + args + " > " + log.string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

/// True when `f` starts with the PNG signature and is larger than min_bytes.
inline bool is_png(const std::filesystem::path& f, std::uintmax_t min_bytes = 4096) {
  std::ifstream in(f, std::ios::binary);
  char sig[8] = {};
  in.read(sig, 8);
  const char png[8] = {'\x89', 'P', 'N', 'G', '\r', '\n', '\x1a', '\n'};
  return in && std::equal(sig, sig + 8, png) && std::filesystem::file_size(f) > min_bytes;
}

}  // namespace rig::study_test
