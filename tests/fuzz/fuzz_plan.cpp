// libFuzzer harness: plan files (TOML, sim/README.md "Plan files") parsed
// with rig::parse_plan_text and resolved by rig::timed_plan. Bad input must come back as
// rig::InputError; any other exception escapes and is a finding.
#include <cstdint>
#include <string>

#include "fuzz_check.h"
#include "rig/proto/plan.h"
#include "rig/proto/run_format.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const rig::Plan plan = rig::parse_plan_text(text, "fuzz-plan.toml");
    const rig::TimedPlan timed = rig::timed_plan(plan, rig::PlanTiming{});
    FUZZ_CHECK(timed.step_count() == plan.step_count() && timed.step_count() > 0);
    for (const auto& p : timed.positions) {
      FUZZ_CHECK(p.static_s >= 0 && p.static_s <= rig::kMaxPlanWindowS);
      for (const auto& r : p.rotations)
        FUZZ_CHECK(r.dwell_s > 0 && r.dwell_s <= rig::kMaxPlanWindowS && r.rate_radps > 0);
    }
  } catch (const rig::InputError& e) {
    FUZZ_CHECK(*e.what() != '\0');
  }
  return 0;
}
