// libFuzzer harness: rig-calibration/1 files (calibration.json) read with
// rig::read_calibration. Bad input must come back as rig::InputError (one
// line naming the parameter); any other exception escapes and is a finding.
#include <cmath>
#include <cstdint>

#include "fuzz_check.h"
#include "fuzz_temp_dir.h"
#include "rig/proto/run_format.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = rig::fuzz::temp_dir() / "calibration.json";
  rig::fuzz::write_file(file, {reinterpret_cast<const char*>(data), size});
  try {
    const rig::Calibration c = rig::read_calibration(file);
    FUZZ_CHECK(c.parameters.k.allFinite() && (!c.has_sigma || c.sigma.allFinite()));
  } catch (const rig::InputError& e) {
    FUZZ_CHECK(*e.what() != '\0');
  }
  return 0;
}
