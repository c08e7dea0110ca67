// libFuzzer harness: rigd's configuration (TOML, systemd/rigd.toml) parsed
// with rig::daemon::parse_config. Bad input must come back as
// rig::InputError naming the key; any other exception escapes and is a
// finding.
#include <cstdint>
#include <string>

#include "fuzz_check.h"
#include "rig/daemon/config.h"
#include "rig/proto/run_format.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    (void)rig::daemon::parse_config(text, "fuzz-rigd.toml");
  } catch (const rig::InputError& e) {
    FUZZ_CHECK(*e.what() != '\0');
  }
  return 0;
}
