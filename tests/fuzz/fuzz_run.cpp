// libFuzzer harness: rig-run/1 run directories (proto/rig-run-format.md)
// read with rig::read_run. The input holds the files separated by lines
// "%%": run.json, steps.csv, table.csv, imu.csv, temperature.csv,
// static.csv, imu_status.csv (a missing part is a missing file;
// temperature.csv and imu_status.csv are also read on their own). Bad input must come back as
// rig::InputError; any other exception escapes and is a finding.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string_view>

#include "fuzz_check.h"
#include "fuzz_temp_dir.h"
#include "rig/proto/run_format.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const char* const kFiles[] = {"run.json",        "steps.csv",  "table.csv",     "imu.csv",
                                       "temperature.csv", "static.csv", "imu_status.csv"};
  const auto dir = rig::fuzz::temp_dir() / "run";
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  std::string_view in(reinterpret_cast<const char*>(data), size);
  bool more = true;
  for (const char* name : kFiles) {
    if (!more) {
      std::filesystem::remove(dir / name, ec);
      continue;
    }
    const size_t sep = in.find("\n%%\n");
    rig::fuzz::write_file(dir / name, in.substr(0, sep));
    if (sep == std::string_view::npos)
      more = false;
    else
      in.remove_prefix(sep + 4);
  }
  if (std::filesystem::exists(dir / "temperature.csv")) {
    try {
      const auto temps = rig::read_temperature_csv(dir / "temperature.csv");
      for (size_t i = 0; i < temps.size(); ++i) {
        FUZZ_CHECK(std::isfinite(temps[i].t_s) && std::isfinite(temps[i].temp_c));
        FUZZ_CHECK(i == 0 || temps[i].t_s > temps[i - 1].t_s);
      }
    } catch (const rig::InputError& e) {
      FUZZ_CHECK(*e.what() != '\0');
    }
  }
  if (std::filesystem::exists(dir / "imu_status.csv")) {
    try {
      const auto rows = rig::read_imu_status_csv(dir / "imu_status.csv");
      for (size_t i = 0; i < rows.size(); ++i) {
        const rig::ImuStatusRun& r = rows[i];
        FUZZ_CHECK(r.start_s <= r.end_s && r.status >= 1 && r.status <= 255 && r.samples >= 1);
        FUZZ_CHECK((r.samples == 1) == (r.start_s == r.end_s));
        FUZZ_CHECK(i == 0 || r.start_s > rows[i - 1].end_s);
      }
    } catch (const rig::InputError& e) {
      FUZZ_CHECK(*e.what() != '\0');
    }
  }
  try {
    const rig::Run run = rig::read_run(dir);
    FUZZ_CHECK(run.info.imu_rate_hz > 0 && std::isfinite(run.info.imu_rate_hz));
    for (size_t i = 0; i < run.imu.size(); ++i) {
      FUZZ_CHECK(std::isfinite(run.imu[i].t_s) && run.imu[i].dtheta_b.allFinite() &&
                 run.imu[i].dv_b.allFinite());
      FUZZ_CHECK(i == 0 || run.imu[i].t_s > run.imu[i - 1].t_s);
    }
    for (const auto& t : run.table) FUZZ_CHECK(std::isfinite(t.t_s) && t.angle_rad.allFinite());
    for (size_t i = 0; i < run.static_windows.size(); ++i) {
      const rig::StaticWindow& w = run.static_windows[i];
      FUZZ_CHECK(w.start_s < w.end_s);
      FUZZ_CHECK(i == 0 || w.start_s >= run.static_windows[i - 1].end_s);
    }
  } catch (const rig::InputError& e) {
    FUZZ_CHECK(*e.what() != '\0');
  }
  return 0;
}
