// `rigsim serve` stand-in for tests until rigsim wires the subcommand in:
// the same code (rig::sim::serve::add_serve_command) behind a tiny CLI.
#include "rig/calib/cli_util.h"
#include "rig/sim/serve/serve.h"

int main(int argc, char** argv) {
  CLI::App app("rig_serve_fixture: rigsim serve for tests");
  app.require_subcommand(1);
  auto serve = rig::sim::serve::add_serve_command(app);
  return rig::run_tool(app, argc, argv, [&] { return serve.run(); });
}
