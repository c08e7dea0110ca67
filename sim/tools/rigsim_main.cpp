// rigsim: turntable and IMU emulator.
#include <cstdio>

#include "rig/calib/cli_util.h"

int main(int argc, char** argv) {
  CLI::App app{"rigsim: turntable and IMU emulator", "rigsim"};
  app.require_subcommand(0);
  return rig::run_tool(app, argc, argv, [&] {
    std::puts(app.help().c_str());
    return rig::kExitOk;
  });
}
