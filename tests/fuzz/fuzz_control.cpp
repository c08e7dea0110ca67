// libFuzzer harness: control requests (proto/control.md) as a hostile client
// sends them, through rigd's own Session (daemon/src/control_server.cpp):
// line framing, the line cap, JSON parsing, the token check and the reply
// encoding. The input after byte 0 is the byte stream a client writes to the
// socket (byte 0, bit 0: a TCP session, which wants the token). The request
// handler is a stub that echoes the request, so the replies carry the
// client's strings back: every line rigd sends must be a JSON object.
// rigd's own command handling (daemon.cpp) needs a running rig and is not
// reached here.
#include <spdlog/spdlog.h>
#include <sys/socket.h>

#include <boost/asio/generic/stream_protocol.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/streambuf.hpp>
#include <boost/asio/write.hpp>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "fuzz_check.h"
#include "rig/daemon/control_server.h"

namespace asio = boost::asio;
using nlohmann::json;
using rig::daemon::Session;

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  spdlog::set_level(spdlog::level::off);  // one warning per unauthorised request otherwise
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const bool tcp = (data[0] & 1) != 0;
  static const std::string kToken = "fuzz-token-0123456789";
  int sv[2];
  FUZZ_CHECK(::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) == 0);

  asio::io_context io;
  rig::daemon::RequestHandler handler = [](const json& req, const std::shared_ptr<Session>&) {
    FUZZ_CHECK(req.is_object() && req["cmd"].is_string());
    return json{{"ok", true}, {"echo", req}};
  };
  const asio::generic::stream_protocol unix_stream(AF_UNIX, 0);
  auto session = std::make_shared<Session>(Session::Socket(io, unix_stream, sv[0]), tcp, kToken,
                                           handler, "fuzz");
  Session::Socket client(io, unix_stream, sv[1]);
  const std::string request(reinterpret_cast<const char*>(data) + 1, size - 1);
  asio::async_write(client, asio::buffer(request), [&](boost::system::error_code, size_t) {
    boost::system::error_code ig;
    client.shutdown(Session::Socket::shutdown_send, ig);
  });
  asio::streambuf replies;
  asio::async_read(client, replies, [](boost::system::error_code, size_t) {});
  session->start(json{{"rigd", "fuzz"}, {"auth", tcp ? "token" : "none"}});
  io.run();
  FUZZ_CHECK(!session->open());

  std::string_view out(static_cast<const char*>(replies.data().data()), replies.size());
  size_t lines = 0;
  while (!out.empty()) {
    const size_t nl = out.find('\n');
    FUZZ_CHECK(nl != std::string_view::npos);  // every reply is a whole line
    const json reply = json::parse(out.substr(0, nl), nullptr, false);
    FUZZ_CHECK(reply.is_object());
    if (lines++ > 0) FUZZ_CHECK(reply.contains("ok") && reply["ok"].is_boolean());
    if (tcp && lines > 1 && reply["ok"] == true)  // only a request with the token gets through
      FUZZ_CHECK(reply["echo"]["token"] == kToken);
    out.remove_prefix(nl + 1);
  }
  return 0;
}
