// Plans rigd may run: "equal-interval" (built in) or a plan file (TOML,
// sim/README.md "Plan files") named by its name in the plan directory
// ([plan] dir). A name is a file name, never a path: letters, digits,
// '_', '-' and '.', not starting with '.', no "..", at most 64 characters;
// NAME or NAME.toml both mean DIR/NAME.toml. The file must be a regular
// file in DIR itself (a symbolic link is refused), at most kMaxPlanBytes.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>

#include "rig/proto/plan.h"

namespace rig::daemon {

inline constexpr std::size_t kMaxPlanBytes = 1 << 20;  // 1 MiB
inline constexpr const char* kBuiltinPlan = "equal-interval";

/// Why `name` is not a plan name ("" when it is one).
std::string plan_name_problem(const std::string& name);

/// Reads and checks plan `name` from `dir`. Blocking: call it off the
/// event loop. Throws InputError("plan \"NAME\": ..."): the messages name
/// the plan (and the line and key of that plan file), nothing else's content.
Plan load_plan(const std::filesystem::path& dir, const std::string& name,
               std::size_t max_bytes = kMaxPlanBytes);

}  // namespace rig::daemon
