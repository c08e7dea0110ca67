// rigd: the calibration daemon (filled in by issue 7).
#include <cstdio>

#include "rig/calib/cli_util.h"

int main(int argc, char** argv) {
  CLI::App app{"rigd: the calibration daemon (filled in by issue 7)", "rigd"};
  app.require_subcommand(0);
  return rig::run_tool(app, argc, argv, [&] {
    std::puts(app.help().c_str());
    return rig::kExitOk;
  });
}
