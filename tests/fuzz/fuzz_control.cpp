// libFuzzer harness: control request lines (proto/control.md) as a hostile
// client sends them, through rigd's own parse_request
// (daemon/src/control_server.cpp): UTF-8 and JSON checks, number range,
// "not an object". The input is split into lines as the session splits its
// byte stream. Every line must either parse to an object with no error, or
// give an error message that fits in a bad_request reply rigd can encode.
// Sessions (framing over a socket, auth handshake, caps, timeouts, TLS) are
// covered by tests/daemon/control_test.cpp and tls_test.cpp, not here.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "fuzz_check.h"
#include "rig/daemon/control_server.h"

using nlohmann::json;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view in(reinterpret_cast<const char*>(data), size);
  while (!in.empty()) {
    const size_t nl = in.find('\n');
    const std::string line(in.substr(0, nl));
    in.remove_prefix(nl == std::string_view::npos ? in.size() : nl + 1);
    std::string error;
    const json req = rig::daemon::parse_request(line, error);
    if (error.empty()) {
      FUZZ_CHECK(req.is_object());
      // rigd echoes "id" and reads "cmd": both must survive a dump.
      (void)req.dump(-1, ' ', false, json::error_handler_t::replace);
    } else {
      const json reply = rig::daemon::error_reply("bad_request", error);
      const std::string text = reply.dump(-1, ' ', false, json::error_handler_t::replace);
      FUZZ_CHECK(json::parse(text, nullptr, false).is_object());
    }
  }
  return 0;
}
