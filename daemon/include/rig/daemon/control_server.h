// The control socket (proto/control.md): a Unix stream socket (mode 0660)
// and an optional TCP listener, newline-delimited JSON, one request per
// line, a banner on connect. Requests over TCP must carry the token.
// Everything runs on the daemon's io_context.
#pragma once

#include <boost/asio/generic/stream_protocol.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/streambuf.hpp>
#include <deque>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace rig::daemon {

class Session;
/// Handles one request; returns the reply (sent as one line).
using RequestHandler =
    std::function<nlohmann::json(const nlohmann::json& req, const std::shared_ptr<Session>&)>;

/// An error reply: {"ok": false, "error": code, "message": message}.
nlohmann::json error_reply(const std::string& code, const std::string& message);

class Session : public std::enable_shared_from_this<Session> {
 public:
  using Socket = boost::asio::generic::stream_protocol::socket;
  Session(Socket s, bool need_token, const std::string& token, RequestHandler& handler,
          std::string peer);
  void start(const nlohmann::json& banner);
  /// Queues one line; closes the session if the peer falls far behind.
  void send(const nlohmann::json& j);
  void close();
  bool open() const { return open_; }
  const std::string& peer() const { return peer_; }

 private:
  void read_next();
  void on_line(std::string line);
  void write_next();
  Socket sock_;
  bool need_token_;
  const std::string& token_;
  RequestHandler& handler_;
  std::string peer_;
  boost::asio::streambuf buf_;
  std::deque<std::string> out_;
  bool writing_ = false, open_ = true, close_after_write_ = false;
};

class ControlServer {
 public:
  ControlServer(boost::asio::io_context& io, RequestHandler handler, std::string token);
  /// Binds the Unix socket (replacing a stale file; mode 0660). Throws
  /// std::runtime_error naming the path.
  void listen_unix(const std::string& path);
  /// Binds HOST:PORT; returns the bound port. Throws naming the address.
  unsigned short listen_tcp(const std::string& host, unsigned short port);
  void close();
  nlohmann::json banner(bool tcp) const;

 private:
  struct Listener;
  void accept_next(const std::shared_ptr<Listener>& l);
  boost::asio::io_context& io_;
  RequestHandler handler_;
  std::string token_;
  std::vector<std::shared_ptr<Listener>> listeners_;
  std::vector<std::weak_ptr<Session>> sessions_;
  std::string unix_path_;
};

}  // namespace rig::daemon
