// `rigsim serve --status-out FILE`: the emulated table as the emulator sees
// it, rewritten (atomically) every few wall milliseconds, for tests that
// check what a master commanded: each axis's mode, angle, rate, motion and
// fault code, and the stops commanded so far.
#pragma once

#include <string>

#include "rig/sim/serve/emulated_rig.h"

namespace rig::sim::serve {

/// Writes the table's state at its simulated time to FILE.tmp, then
/// renames it to `file`. The caller holds the table's
/// mutex. Throws InputError naming the file if it cannot be written.
void write_serve_status(const std::string& file, const SimTable& table);

}  // namespace rig::sim::serve
