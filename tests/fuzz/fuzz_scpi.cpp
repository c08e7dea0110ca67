// libFuzzer harness: the SCPI turntable's reply lines (rig/proto/scpi.h) as
// a malicious table would send them, parsed with the functions the driver
// uses (split into response units, every unit as an error-queue entry, an
// *IDN? reply, a :READ:AXIS? reply, :SYSTEM:SAFETY?, a number), and the same
// bytes as a received command line, as the emulated table parses it. A
// parser may throw ParseError, nothing else; what it accepts round-trips.
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

#include "fuzz_check.h"
#include "rig/proto/scpi.h"

namespace scpi = rig::proto::scpi;

namespace {
template <class F>
void tolerate(F&& f) {
  try {
    f();
  } catch (const scpi::ParseError&) {
  }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view line(reinterpret_cast<const char*>(data), size);
  tolerate([&] {
    for (auto u : scpi::split_units(line)) {
      tolerate([&] {
        const auto e = scpi::parse_error(u);
        const auto back = scpi::parse_error(e.to_string());
        FUZZ_CHECK(back.code == e.code && back.text == e.text);
      });
      tolerate([&] {
        const auto id = scpi::parse_identity(u);
        FUZZ_CHECK(!id.model.empty() && !id.manufacturer.empty() && !id.firmware.empty());
        (void)id.speaks_protocol();
      });
      tolerate([&] {
        const auto a = scpi::parse_axis(u);
        FUZZ_CHECK(std::isfinite(a.position_deg) && std::isfinite(a.rate_deg_s));
        FUZZ_CHECK(a.status <= 255 && a.fault <= 65535);
        FUZZ_CHECK(scpi::parse_string(scpi::quote(a.fault_text)) == a.fault_text);
      });
      tolerate([&] { (void)scpi::parse_safety(u); });
      tolerate([&] {
        const double v = scpi::parse_number(u);
        FUZZ_CHECK(std::isfinite(v));
        FUZZ_CHECK(std::fabs(scpi::parse_number(scpi::format_number(v)) - v) <=
                   1e-9 + 1e-15 * std::fabs(v));
      });
      tolerate([&] {
        const auto p = scpi::parse_unit(u);
        FUZZ_CHECK(!p.header.empty());
        (void)scpi::header_is(p, "DEMAND:POSITION");
      });
    }
  });
  return 0;
}
