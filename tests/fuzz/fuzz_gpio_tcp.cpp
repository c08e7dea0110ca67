// libFuzzer harness: rig-gpio/1 lines (rig/proto/gpio_tcp.h) as a hostile
// peer sends them, one per '\n': state lines (server -> rigd) and set
// requests (client -> server). A parsed line must format back to a line of
// at most kMaxLine bytes that parses to the same values.
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

#include "fuzz_check.h"
#include "rig/proto/gpio_tcp.h"

namespace gpio = rig::proto::gpio;

namespace {
std::string_view strip_newline(std::string_view s) {
  FUZZ_CHECK(!s.empty() && s.back() == '\n');
  return s.substr(0, s.size() - 1);
}

void one_line(std::string_view line) {
  if (const auto st = gpio::parse_state(line)) {
    const std::string text = gpio::format_state(*st);
    FUZZ_CHECK(text.size() <= gpio::kMaxLine);
    const auto back = gpio::parse_state(strip_newline(text));
    FUZZ_CHECK(back && back->seq == st->seq && back->levels == st->levels &&
               back->mono_ns == st->mono_ns);
    FUZZ_CHECK((std::isnan(back->t_s) && std::isnan(st->t_s)) || back->t_s == st->t_s ||
               std::fabs(back->t_s - st->t_s) <= 1e-8 * std::fabs(st->t_s));
  }
  std::string error;
  if (const auto set = gpio::parse_set(line, error)) {
    const std::string text = gpio::format_set(*set);
    FUZZ_CHECK(text.size() <= gpio::kMaxLine);
    std::string e2;
    const auto back = gpio::parse_set(strip_newline(text), e2);
    FUZZ_CHECK(back && back->estop == set->estop && back->interlock == set->interlock &&
               back->ready == set->ready);
  } else {
    FUZZ_CHECK(!error.empty());
  }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view in(reinterpret_cast<const char*>(data), size);
  while (!in.empty()) {
    const size_t nl = in.find('\n');
    const std::string_view line = in.substr(0, nl);
    if (line.size() <= gpio::kMaxLine) one_line(line);  // longer lines: the client drops them
    if (nl == std::string_view::npos) break;
    in.remove_prefix(nl + 1);
  }
  return 0;
}
