// The control socket (proto/control.md): a Unix stream socket (mode 0660
// from its creation) and an optional TCP listener (TLS, or plain only when
// configured insecure), newline-delimited JSON, one request per line, a
// banner on connect. TCP sessions authenticate first (auth request or a
// token in the request) within the handshake time; each listener has its
// own session cap; wrong tokens back off per peer address. Everything runs
// on the daemon's io_context.
#pragma once

#include <boost/asio/generic/stream_protocol.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ssl/context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace rig::daemon {

class Session;
/// Handles one request; returns the reply (sent as one line). A handler
/// that cannot answer at once calls `Session::defer()` and later
/// `Session::complete(reply)`; the returned value is then ignored.
using RequestHandler =
    std::function<nlohmann::json(const nlohmann::json& req, const std::shared_ptr<Session>&)>;

/// An error reply: {"ok": false, "error": code, "message": message}.
nlohmann::json error_reply(const std::string& code, const std::string& message);

/// Parses one request line. On failure returns null or the non-object and
/// sets `error` to why (invalid UTF-8 / JSON at byte N, a number out of
/// range, not an object); the bad_request message.
nlohmann::json parse_request(const std::string& line, std::string& error);

/// The limits of the control listeners (proto/control.md "Limits").
struct ControlLimits {
  size_t unix_sessions = 32;                        ///< open Unix-socket sessions
  size_t tcp_sessions = 32;                         ///< authenticated TCP sessions
  size_t tcp_pending = 64;                          ///< TCP connections not yet authenticated
  std::chrono::milliseconds handshake{2000};        ///< TLS handshake + auth after accept
  std::chrono::milliseconds idle{300000};           ///< no request and no line sent
  std::chrono::milliseconds backoff_first{500};     ///< reply delay after the first wrong token
  std::chrono::milliseconds backoff_max{8000};      ///< ... doubling per wrong token up to this
  std::chrono::milliseconds backoff_forget{60000};  ///< a peer's count resets after this quiet
};

class ControlServer;

/// One client connection; the stream (Unix, TCP or TLS) is hidden behind it.
class Session : public std::enable_shared_from_this<Session> {
 public:
  virtual ~Session() = default;
  /// Queues one line; closes the session if the peer falls far behind.
  virtual void send(const nlohmann::json& j) = 0;
  virtual void close() = 0;
  /// The request being handled is answered later with complete(); no
  /// further request is read until then (replies stay in order).
  virtual void defer() = 0;
  virtual void complete(nlohmann::json reply) = 0;
  bool open() const { return open_; }
  const std::string& peer() const { return peer_; }

 protected:
  explicit Session(std::string peer) : peer_(std::move(peer)) {}
  bool open_ = true;
  std::string peer_;
};

class ControlServer {
 public:
  ControlServer(boost::asio::io_context& io, RequestHandler handler, std::string token,
                ControlLimits limits = {});
  ~ControlServer();
  /// Binds the Unix socket (replacing a stale file), created with mode
  /// 0660. Throws std::runtime_error naming the path.
  void listen_unix(const std::string& path);
  /// Binds HOST:PORT; `tls` null = plain TCP. Returns the bound port.
  /// Throws naming the address.
  unsigned short listen_tcp(const std::string& host, unsigned short port,
                            std::shared_ptr<boost::asio::ssl::context> tls);
  void close();
  nlohmann::json banner(bool tcp) const;

  // Used by the sessions.
  struct Listener;
  struct PeerFailures {
    int count = 0;  ///< wrong tokens in this burst
    std::chrono::steady_clock::time_point last{}, next_reply{};
  };
  /// A wrong token from `addr`: when its reply may go out (the back-off).
  std::chrono::steady_clock::time_point on_wrong_token(const std::string& addr);
  bool token_ok(const std::string& t) const;
  RequestHandler& handler() { return handler_; }
  const ControlLimits& limits() const { return limits_; }

 private:
  void accept_next(const std::shared_ptr<Listener>& l);
  void sweep();
  boost::asio::io_context& io_;
  RequestHandler handler_;
  std::string token_;
  ControlLimits limits_;
  std::vector<std::shared_ptr<Listener>> listeners_;
  std::map<std::string, PeerFailures> failures_;
  boost::asio::steady_timer sweep_timer_;
  std::string unix_path_;
};

}  // namespace rig::daemon
