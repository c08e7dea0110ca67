// Shared top-level handling for the rig command-line tools: CLI11 parse
// errors and InputError become one line on stderr and exit code 2.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <functional>

#include "rig/base/input_error.h"

namespace rig {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;   ///< the work failed (not the input)
inline constexpr int kExitUsage = 2;     ///< usage or input error
inline constexpr int kExitRejected = 3;  ///< the result failed a quality check (not written)

/// Parses argv and runs `body`; maps errors to exit codes.
inline int run_tool(CLI::App& app, int argc, char** argv, const std::function<int()>& body) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitUsage;
  }
  try {
    return body();
  } catch (const InputError& e) {
    std::fprintf(stderr, "%s: error: %s\n", app.get_name().c_str(), e.what());
    return kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", app.get_name().c_str(), e.what());
    return kExitFailure;
  }
}

}  // namespace rig
