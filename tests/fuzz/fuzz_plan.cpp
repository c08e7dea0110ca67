// libFuzzer harness: plan files (TOML, sim/README.md "Plan files") parsed
// with rig::parse_plan_text. Bad input must come back as
// rig::InputError; any other exception escapes and is a finding.
#include <cstdint>
#include <string>

#include "fuzz_check.h"
#include "rig/proto/plan.h"
#include "rig/proto/run_format.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    (void)rig::parse_plan_text(text, "fuzz-plan.toml");
  } catch (const rig::InputError& e) {
    FUZZ_CHECK(*e.what() != '\0');
  }
  return 0;
}
