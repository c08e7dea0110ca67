// rigcal: offline calibration of recorded rig-run/1 runs. Each subcommand
// lives in its own cmd_*.cpp.
#include "commands.h"
#include "rig/base/cli_util.h"

int main(int argc, char** argv) {
  CLI::App app{"rigcal: offline calibration of recorded rig-run/1 runs", "rigcal"};
  app.require_subcommand(1);
  const rig::rigcal::Command commands[] = {
      rig::rigcal::add_solve_command(app),      rig::rigcal::add_plan_command(app),
      rig::rigcal::add_montecarlo_command(app), rig::rigcal::add_compare_command(app),
      rig::rigcal::add_navtest_command(app),    rig::rigcal::add_history_command(app),
      rig::rigcal::add_diff_command(app),       rig::rigcal::add_export_command(app),
      rig::rigcal::add_allan_command(app),      rig::rigcal::add_report_command(app),
      rig::rigcal::add_design_command(app),
  };
  return rig::run_tool(app, argc, argv, [&]() -> int {
    for (const auto& c : commands)
      if (int rc = c(); rc >= 0) return rc;
    return rig::kExitUsage;
  });
}
