// rigcal: offline calibration tool.
#include <cstdio>

#include "rig/calib/cli_util.h"

int main(int argc, char** argv) {
  CLI::App app{"rigcal: offline calibration tool", "rigcal"};
  app.require_subcommand(0);
  return rig::run_tool(app, argc, argv, [&] {
    std::puts(app.help().c_str());
    return rig::kExitOk;
  });
}
