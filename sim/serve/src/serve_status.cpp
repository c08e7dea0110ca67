#include "rig/sim/serve/serve_status.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "rig/base/input_error.h"
#include "rig/base/units.h"

namespace rig::sim::serve {

namespace {
const char* mode_name(AxisMode m) {
  switch (m) {
    case AxisMode::position:
      return "position";
    case AxisMode::rate:
      return "rate";
    case AxisMode::off:
      break;
  }
  return "off";
}
nlohmann::json num_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}
}  // namespace

void write_serve_status(const std::string& file, const SimTable& table) {
  const Turntable& tt = table.turntable();
  const Vec3 rates = tt.true_rates(tt.now());
  nlohmann::json axes = nlohmann::json::array();
  for (int a = 0; a < kNumAxes; ++a) {
    const AxisStatus s = tt.status(a);
    axes.push_back({{"mode", mode_name(s.mode)},
                    {"angle_deg", s.reported_rad / kDeg},
                    {"rate_dps", rates[a] / kDeg},
                    {"moving", s.moving},
                    {"fault_code", s.fault_code}});
  }
  const nlohmann::json j = {
      {"format", "rigsim-serve-status/1"},
      {"t_s", tt.now()},
      {"estop", table.estop()},
      {"interlock_closed", table.interlock_closed()},
      {"stops_commanded", table.stops_commanded()},
      {"last_stop_commanded_t_s", num_or_null(table.last_stop_commanded_t_s())},
      {"axes", axes}};
  const std::string tmp = file + ".tmp";
  {
    std::ofstream o(tmp);
    o << j.dump() << "\n";
    if (!o) throw InputError("--status-out " + file + ": cannot write " + tmp);
  }
  if (std::rename(tmp.c_str(), file.c_str()) != 0)
    throw InputError("--status-out " + file + ": cannot rename " + tmp + " to it");
}

}  // namespace rig::sim::serve
