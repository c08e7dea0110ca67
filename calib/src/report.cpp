#include "rig/calib/report.h"

#include <cmath>
#include <cstdio>

namespace rig {

std::string parameter_table(const ParamVec& value, const ParamVec& sigma,
                            const std::optional<ParamVec>& truth) {
  std::string out;
  char line[256];
  if (truth)
    std::snprintf(line, sizeof line, "%-6s %-7s %14s %12s %14s %12s %8s\n", "param", "unit",
                  "estimate", "sigma", "truth", "error", "err/sig");
  else
    std::snprintf(line, sizeof line, "%-6s %-7s %14s %12s\n", "param", "unit", "estimate", "sigma");
  out += line;
  for (int i = 0; i < kNumParams; ++i) {
    const double u = param_unit_si(i);
    const std::string name(kParamNames[i]), unit(param_unit_name(i));
    if (truth) {
      const double err = value[i] - (*truth)[i];
      const double ratio = sigma[i] > 0 ? err / sigma[i] : NAN;
      std::snprintf(line, sizeof line, "%-6s %-7s %14.6f %12.6f %14.6f %12.6f %8.2f\n",
                    name.c_str(), unit.c_str(), value[i] / u, sigma[i] / u, (*truth)[i] / u,
                    err / u, ratio);
    } else {
      std::snprintf(line, sizeof line, "%-6s %-7s %14.6f %12.6f\n", name.c_str(), unit.c_str(),
                    value[i] / u, sigma[i] / u);
    }
    out += line;
  }
  return out;
}

}  // namespace rig
