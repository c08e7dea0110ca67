// `rigsim serve`: the emulated rig on the real wires. Until the full
// emulator engine is wired in, the table is SimpleTable and the IMU is a
// perfect (error-free) IMU on that table at 45 deg N; both sit behind
// TableBackend / ImuProducer so rig::sim's models drop in.
#pragma once

#include <CLI/CLI.hpp>
#include <array>
#include <functional>
#include <mutex>

#include "rig/sim/serve/imu_publisher.h"
#include "rig/sim/serve/table_backend.h"

namespace rig::sim::serve {

/// The `serve` subcommand: after parsing, `if (serve.sub->parsed()) return
/// serve.run();` inside rig::run_tool's body (errors become exit codes there).
struct ServeCommand {
  CLI::App* sub = nullptr;
  std::function<int()> run;
};
/// Adds the `serve` subcommand to rigsim.
ServeCommand add_serve_command(CLI::App& app);

/// A perfect IMU strapped to the table's inner axis: Earth rate and gravity
/// at `latitude_rad` through the table attitude (horizontal geometry),
/// plus the table's own rotation. Locks `m` around table access.
ImuProducer perfect_imu_on(TableBackend& table, std::mutex& m, double latitude_rad, double rate_hz);

}  // namespace rig::sim::serve
