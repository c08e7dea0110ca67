// libFuzzer harness: term-set text ("core+Ka2", "all", ... as given on the
// command line, in scenario files and in rigd's config) parsed with
// rig::TermSet::parse, and the same text as a pinned term ("--fix
// NAME=VALUE") with rig::parse_fixed_term. Bad input must come back as
// rig::InputError; a set that parses must print (str()) to text that parses
// to the same set, with one name per term, core first; a pinned term must
// name a term and a finite value. Any other exception escapes and is a finding.
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

#include "fuzz_check.h"
#include "rig/base/input_error.h"
#include "rig/base/term_set.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const rig::TermSet set = rig::TermSet::parse(text, "fuzz --terms");
    FUZZ_CHECK(rig::TermSet::parse(set.str()) == set);
    FUZZ_CHECK(static_cast<int>(set.names().size()) == set.size());
    FUZZ_CHECK(static_cast<int>(set.indices().size()) == set.size());
    FUZZ_CHECK(set.size() >= rig::kNumParams && set.indices().front() == 0);
  } catch (const rig::InputError& e) {
    FUZZ_CHECK(*e.what() != '\0');
  }
  try {
    const rig::FixedTerm fixed = rig::parse_fixed_term(text, "fuzz --fix");
    FUZZ_CHECK(fixed.index >= 0 && fixed.index < rig::kNumTerms);
    FUZZ_CHECK(std::isfinite(fixed.value_si));
  } catch (const rig::InputError& e) {
    FUZZ_CHECK(*e.what() != '\0');
  }
  return 0;
}
