// rigcal subcommands, one file each; rigcal_main.cpp registers them.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "rig/base/cli_util.h"
#include "rig/proto/run_format.h"

namespace rig::rigcal {

/// Adds a subcommand to `app`; returns the function that runs it.
using Command = std::function<int()>;
Command add_solve_command(CLI::App& app);
Command add_plan_command(CLI::App& app);
Command add_montecarlo_command(CLI::App& app);
Command add_compare_command(CLI::App& app);
Command add_navtest_command(CLI::App& app);
Command add_history_command(CLI::App& app);
Command add_diff_command(CLI::App& app);
Command add_export_command(CLI::App& app);
Command add_design_command(CLI::App& app);

/// After a solve (cmd_records.cpp): checks `calibration` (a rig-calibration/1
/// document of the run in `run_dir`) against `acceptance_file` (none: the
/// run's acceptance.json, if any) and prints the table; adds its record to
/// `records_url` unless "". Returns the exit code: 1 when the record failed
/// (the calibration written is kept; the message says how to add it later).
/// `run`: the recording, for the record's Allan figures (null: none).
int accept_and_record(const std::string& run_dir, const nlohmann::json& calibration,
                      const std::string& acceptance_file, const std::string& records_url,
                      const Run* run = nullptr);
Command add_allan_command(CLI::App& app);
Command add_report_command(CLI::App& app);

}  // namespace rig::rigcal
