#include "rig/daemon/control_server.h"

#include <spdlog/spdlog.h>
#include <sys/stat.h>

#include <boost/asio/basic_socket_acceptor.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/local/stream_protocol.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/read_until.hpp>
#include <boost/asio/ssl/stream.hpp>
#include <boost/asio/streambuf.hpp>
#include <boost/asio/write.hpp>
#include <deque>
#include <filesystem>
#include <optional>

#include "rig/daemon/version.h"

namespace rig::daemon {

namespace asio = boost::asio;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;
using Socket = asio::generic::stream_protocol::socket;
using TlsStream = asio::ssl::stream<Socket>;

struct ControlServer::Listener {
  explicit Listener(asio::io_context& io) : acceptor(io) {}
  asio::basic_socket_acceptor<asio::generic::stream_protocol> acceptor;
  bool tcp = false;
  std::shared_ptr<asio::ssl::context> tls;  ///< null: plain
  std::string name;
  std::vector<std::weak_ptr<Session>> counted;  ///< Unix sessions, authenticated TCP sessions
  std::vector<std::weak_ptr<Session>> pending;  ///< TCP sessions not yet authenticated
};

namespace {
constexpr size_t kMaxQueued = 512;  // lines waiting for a slow peer
// A wrong token whose delayed reply would go out later than this is not
// answered: the connection is closed at once.
constexpr auto kMaxBackoffQueue = std::chrono::seconds(10);
constexpr auto kCloseGrace = std::chrono::seconds(1);  // for the last line before a close
constexpr auto kSweepPeriod = std::chrono::seconds(5);

bool same_token(const std::string& a, const std::string& b) {
  // Constant time in the token's length.
  unsigned char d = a.size() == b.size() ? 0 : 1;
  for (size_t i = 0; i < b.size(); ++i)
    d |= static_cast<unsigned char>((i < a.size() ? a[i] : 0) ^ b[i]);
  return d == 0;
}

void prune(std::vector<std::weak_ptr<Session>>& v) {
  std::erase_if(v, [](const std::weak_ptr<Session>& w) {
    auto p = w.lock();
    return !p || !p->open();
  });
}

std::string tcp_address(const Socket& s) {
  boost::system::error_code ec;
  const auto g = s.remote_endpoint(ec);
  if (ec) return "?";
  asio::ip::tcp::endpoint ep;
  std::memcpy(ep.data(), g.data(), std::min<size_t>(g.size(), sizeof(sockaddr_in6)));
  return ep.address().to_string();
}

Socket& socket_of(Socket& s) {
  return s;
}
Socket& socket_of(TlsStream& s) {
  return s.next_layer();
}

template <class Handler>
void handshake(Socket& s, Handler h) {
  asio::post(s.get_executor(), [h] { h(boost::system::error_code{}); });
}
template <class Handler>
void handshake(TlsStream& s, Handler h) {
  s.async_handshake(asio::ssl::stream_base::server, h);
}

/// One session over a stream: plain socket (Unix, insecure TCP) or TLS.
template <class Stream>
class StreamSession final : public Session {
 public:
  template <class... StreamArgs>
  StreamSession(ControlServer& server, std::shared_ptr<ControlServer::Listener> l, std::string peer,
                std::string addr, StreamArgs&&... stream_args)
      : Session(std::move(peer)),
        stream_(std::forward<StreamArgs>(stream_args)...),
        server_(server),
        listener_(std::move(l)),
        addr_(std::move(addr)),
        timer_(socket_of(stream_).get_executor()),
        buf_(kMaxRequestLine) {
    authed_ = !listener_->tcp;
  }

  void start() {
    const auto now = Clock::now();
    deadline_ = now + (authed_ ? server_.limits().idle : server_.limits().handshake);
    arm(deadline_);
    auto self = std::static_pointer_cast<StreamSession>(shared_from_this());
    handshake(stream_, [self](boost::system::error_code ec) {
      if (!self->open_) return;
      if (ec) {
        self->close();
        return;
      }
      self->greeted_ = true;
      self->send(self->server_.banner(self->listener_->tcp));
      self->read_next();
    });
  }

  void send(const json& j) override {
    if (!open_) return;
    if (out_.size() >= kMaxQueued) {
      spdlog::warn("control: {} is not reading; closing", peer_);
      close();
      return;
    }
    out_.push_back(j.dump(-1, ' ', false, json::error_handler_t::replace) + "\n");
    if (!writing_) write_next();
  }

  void close() override {
    if (!open_) return;
    open_ = false;
    timer_.cancel();
    boost::system::error_code ec;
    socket_of(stream_).shutdown(Socket::shutdown_both, ec);
    socket_of(stream_).close(ec);
  }

  void defer() override { deferred_ = true; }

  void complete(json reply) override {
    if (!deferred_) return;
    deferred_ = false;
    if (!open_) return;
    if (!pending_id_.is_null()) reply["id"] = pending_id_;
    send(reply);
    touch();
    if (!reading_) read_next();
  }

 private:
  void touch() {
    if (authed_) deadline_ = Clock::now() + server_.limits().idle;
  }
  void arm(Clock::time_point at) {
    auto self = std::static_pointer_cast<StreamSession>(shared_from_this());
    timer_.expires_at(at);
    timer_.async_wait([self](boost::system::error_code ec) {
      if (!ec && self->open_) self->on_timer();
    });
  }
  void close_soon(const json& last) {
    closing_ = true;
    close_after_write_ = true;
    send(last);
    arm(Clock::now() + kCloseGrace);
  }
  void on_timer() {
    const auto now = Clock::now();
    if (closing_) {
      close();
      return;
    }
    if (backoff_reply_) {
      if (now < backoff_at_) {
        arm(backoff_at_);
        return;
      }
      json r = std::move(*backoff_reply_);
      backoff_reply_.reset();
      close_soon(r);
      return;
    }
    if (now < deadline_) {
      arm(deadline_);
      return;
    }
    if (deferred_) {  // the daemon is still working on a request: not idle
      deadline_ = now + server_.limits().idle;
      arm(deadline_);
      return;
    }
    if (!greeted_)  // the TLS handshake did not finish: nothing can be said
      close();
    else if (!authed_)
      close_soon(
          error_reply("auth_timeout", "no {\"cmd\":\"auth\",\"token\":...} within " +
                                          std::to_string(server_.limits().handshake.count()) +
                                          " ms of the banner; connection closed"));
    else
      close_soon(
          error_reply("idle_timeout", "no request and no event for " +
                                          std::to_string(server_.limits().idle.count() / 1000) +
                                          " s; connection closed"));
  }

  void read_next() {
    if (!open_ || deferred_ || closing_) return;
    reading_ = true;
    auto self = std::static_pointer_cast<StreamSession>(shared_from_this());
    asio::async_read_until(stream_, buf_, '\n', [self](boost::system::error_code ec, size_t n) {
      self->reading_ = false;
      if (!self->open_) return;
      if (ec == asio::error::not_found) {
        self->close_soon(error_reply("line_too_long", "request line longer than " +
                                                          std::to_string(kMaxRequestLine) +
                                                          " bytes; connection closed"));
        return;
      }
      if (ec) {
        self->close();
        return;
      }
      std::string line(asio::buffers_begin(self->buf_.data()),
                       asio::buffers_begin(self->buf_.data()) + static_cast<std::ptrdiff_t>(n));
      self->buf_.consume(n);
      self->touch();
      self->on_line(std::move(line));
      self->read_next();
    });
  }

  /// A wrong token: the reply waits for the peer's back-off, then the
  /// connection closes.
  void wrong_token() {
    const auto at = server_.on_wrong_token(addr_);
    if (at - Clock::now() > kMaxBackoffQueue) {
      close();
      return;
    }
    json r = error_reply("unauthorized", "wrong token; check the token file (connection closed)");
    if (!pending_id_.is_null()) r["id"] = pending_id_;
    backoff_reply_ = std::move(r);
    backoff_at_ = at;
    deferred_ = true;  // read nothing more
    arm(at);
  }

  void on_line(std::string line) {
    while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
    if (line.empty()) return;
    std::string error;
    const json req = parse_request(line, error);
    pending_id_ = req.is_object() && req.contains("id") ? req["id"] : json();
    json reply;
    const bool has_token = req.is_object() && req.contains("token");
    const bool token_right =
        has_token && req["token"].is_string() && server_.token_ok(req["token"].get<std::string>());
    if (!error.empty()) {
      reply = error_reply("bad_request", error);
    } else if (!req.contains("cmd") || !req["cmd"].is_string()) {
      reply = error_reply("bad_request", "missing \"cmd\" (a string)");
    } else if (listener_->tcp && has_token && !token_right) {
      wrong_token();
      return;
    } else if (req["cmd"] == "auth") {
      if (listener_->tcp && !has_token) {
        reply =
            error_reply("bad_request", "auth needs \"token\" (the first line of the token file)");
      } else {
        if (!authed_ && !authenticate()) return;
        reply = {{"ok", true}, {"auth", listener_->tcp ? "token" : "none"}};
      }
    } else if (!authed_ && !token_right) {
      reply =
          error_reply("unauthorized",
                      "authenticate first: send {\"cmd\":\"auth\",\"token\":\"<the token "
                      "file's first line>\"} within " +
                          std::to_string(server_.limits().handshake.count()) + " ms of the banner");
    } else {
      if (!authed_ && !authenticate()) return;
      try {
        reply = server_.handler()(req, shared_from_this());
      } catch (const std::exception& e) {
        reply = error_reply("internal", e.what());
      }
      if (deferred_) return;
    }
    if (!pending_id_.is_null()) reply["id"] = pending_id_;
    send(reply);
  }

  /// Moves the session from pending to counted; false (and closing) when
  /// the listener is full.
  bool authenticate() {
    auto& l = *listener_;
    prune(l.counted);
    std::erase_if(l.pending, [this](const std::weak_ptr<Session>& w) {
      auto p = w.lock();
      return !p || p.get() == this;
    });
    if (l.counted.size() >= server_.limits().tcp_sessions) {
      close_soon(error_reply("busy", "too many authenticated sessions on " + l.name + " (" +
                                         std::to_string(server_.limits().tcp_sessions) +
                                         "); try again later"));
      return false;
    }
    l.counted.push_back(shared_from_this());
    authed_ = true;
    touch();
    return true;
  }

  void write_next() {
    if (out_.empty()) {
      writing_ = false;
      if (close_after_write_) close();
      return;
    }
    writing_ = true;
    auto self = std::static_pointer_cast<StreamSession>(shared_from_this());
    asio::async_write(stream_, asio::buffer(out_.front()),
                      [self](boost::system::error_code ec, size_t) {
                        if (ec) {
                          self->close();
                          return;
                        }
                        self->out_.pop_front();
                        self->touch();  // events flowing to a watcher: not idle
                        self->write_next();
                      });
  }

  Stream stream_;
  ControlServer& server_;
  std::shared_ptr<ControlServer::Listener> listener_;
  std::string addr_;  ///< peer IP address (TCP), for the back-off
  asio::steady_timer timer_;
  Clock::time_point deadline_{}, backoff_at_{};
  std::optional<json> backoff_reply_;
  asio::streambuf buf_;
  std::deque<std::string> out_;
  json pending_id_;
  bool greeted_ = false;  ///< the banner is out (after the TLS handshake)
  bool authed_ = false, deferred_ = false, reading_ = false, closing_ = false;
  bool writing_ = false, close_after_write_ = false;
};

/// Refuses a connection over the cap: a busy line where the stream is plain.
void refuse(Socket& s, bool plain, const std::string& why) {
  boost::system::error_code ig;
  if (plain) {
    const std::string line = error_reply("busy", why).dump() + "\n";
    s.non_blocking(true, ig);
    s.send(asio::buffer(line), 0, ig);
  }
  s.close(ig);
}

}  // namespace

json error_reply(const std::string& code, const std::string& message) {
  return {{"ok", false}, {"error", code}, {"message", message}};
}

json parse_request(const std::string& line, std::string& error) {
  try {
    json j = json::parse(line);
    if (!j.is_object())
      error = "not a JSON object; send one object per line, e.g. {\"cmd\":\"status\"}";
    return j;
  } catch (const json::parse_error& e) {
    const std::string what = e.what();
    if (what.find("UTF-8") != std::string::npos)
      error = "invalid UTF-8 at byte " + std::to_string(e.byte) +
              "; requests must be UTF-8 JSON, one object per line";
    else
      error = "invalid JSON at byte " + std::to_string(e.byte) +
              "; send one object per line, e.g. {\"cmd\":\"status\"}";
  } catch (const json::out_of_range&) {
    error = "a number is out of range (it must fit a double, |x| < 1.8e308)";
  } catch (const json::exception&) {
    error = "invalid JSON; send one object per line, e.g. {\"cmd\":\"status\"}";
  }
  return nullptr;
}

ControlServer::ControlServer(asio::io_context& io, RequestHandler handler, std::string token,
                             ControlLimits limits)
    : io_(io),
      handler_(std::move(handler)),
      token_(std::move(token)),
      limits_(limits),
      sweep_timer_(io) {}

ControlServer::~ControlServer() = default;

json ControlServer::banner(bool tcp) const {
  return {{"rigd", kVersion},
          {"protocol", kProtocol},
          {"auth", tcp ? "token" : "none"},
          {"max_line", kMaxRequestLine}};
}

bool ControlServer::token_ok(const std::string& t) const {
  return !token_.empty() && same_token(t, token_);
}

Clock::time_point ControlServer::on_wrong_token(const std::string& addr) {
  const auto now = Clock::now();
  PeerFailures& f = failures_[addr];
  if (f.count == 0) {
    spdlog::warn(
        "control: wrong token from {}; its further wrong tokens are answered after a growing "
        "delay (up to {} s) and counted, not logged",
        addr, limits_.backoff_max.count() / 1000.0);
  }
  ++f.count;
  f.last = now;
  auto delay = limits_.backoff_first;
  for (int i = 1; i < f.count && delay < limits_.backoff_max; ++i) delay *= 2;
  delay = std::min(delay, limits_.backoff_max);
  f.next_reply = std::max(now, f.next_reply) + delay;
  return f.next_reply;
}

void ControlServer::sweep() {
  const auto now = Clock::now();
  for (auto it = failures_.begin(); it != failures_.end();) {
    if (now - it->second.last > limits_.backoff_forget) {
      if (it->second.count > 1)
        spdlog::warn("control: {} wrong tokens from {} in that burst; its back-off is reset",
                     it->second.count, it->first);
      it = failures_.erase(it);
    } else {
      ++it;
    }
  }
  sweep_timer_.expires_after(kSweepPeriod);
  sweep_timer_.async_wait([this](boost::system::error_code ec) {
    if (!ec) sweep();
  });
}

void ControlServer::listen_unix(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!path.empty() && fs::path(path).has_parent_path())
    fs::create_directories(fs::path(path).parent_path(), ec);
  if (fs::is_socket(path, ec)) {
    // Stale (no one accepts) -> replace; live -> another rigd owns it.
    asio::io_context probe_io;
    asio::local::stream_protocol::socket probe(probe_io);
    boost::system::error_code pec;
    probe.connect(asio::local::stream_protocol::endpoint(path), pec);
    if (!pec)
      throw std::runtime_error("control socket " + path +
                               ": another rigd is listening there; stop it or set [control] unix");
    fs::remove(path, ec);
  }
  auto l = std::make_shared<Listener>(io_);
  l->name = "unix:" + path;
  asio::local::stream_protocol::endpoint ep(path);
  try {
    l->acceptor.open(asio::generic::stream_protocol(AF_UNIX, 0));
    // The file gets 0660 as bind creates it: no moment where others may
    // connect. rigd is single-threaded while it opens its listeners.
    const mode_t old = ::umask(0117);
    boost::system::error_code bec;
    l->acceptor.bind(ep, bec);
    ::umask(old);
    if (bec) throw boost::system::system_error(bec);
    l->acceptor.listen();
  } catch (const boost::system::system_error& e) {
    throw std::runtime_error("control socket " + path + ": " + e.what());
  }
  unix_path_ = path;
  listeners_.push_back(l);
  accept_next(l);
}

unsigned short ControlServer::listen_tcp(const std::string& host, unsigned short port,
                                         std::shared_ptr<asio::ssl::context> tls) {
  auto l = std::make_shared<Listener>(io_);
  l->tcp = true;
  l->tls = std::move(tls);
  try {
    const auto addr = asio::ip::make_address(host);
    asio::ip::tcp::endpoint ep(addr, port);
    l->acceptor.open(asio::generic::stream_protocol(ep.protocol().family(), IPPROTO_TCP));
    l->acceptor.set_option(asio::socket_base::reuse_address(true));
    l->acceptor.bind(ep);
    l->acceptor.listen();
    asio::ip::tcp::endpoint bound;
    const auto g = l->acceptor.local_endpoint();
    std::memcpy(bound.data(), g.data(), std::min<size_t>(g.size(), sizeof(sockaddr_in6)));
    port = bound.port();
  } catch (const boost::system::system_error& e) {
    throw std::runtime_error("control tcp " + host + ":" + std::to_string(port) + ": " + e.what());
  }
  l->name = std::string(l->tls ? "tls:" : "tcp:") + host + ":" + std::to_string(port);
  listeners_.push_back(l);
  accept_next(l);
  if (failures_.empty()) sweep();
  return port;
}

void ControlServer::accept_next(const std::shared_ptr<Listener>& l) {
  l->acceptor.async_accept([this, l](boost::system::error_code ec, Socket s) {
    if (ec == asio::error::operation_aborted || !l->acceptor.is_open()) return;
    if (!ec) {
      prune(l->counted);
      prune(l->pending);
      auto& slots = l->tcp ? l->pending : l->counted;
      const size_t cap = l->tcp ? limits_.tcp_pending : limits_.unix_sessions;
      if (slots.size() >= cap) {
        refuse(s, !l->tls,
               "too many control connections on " + l->name + " (" + std::to_string(cap) +
                   (l->tcp ? " not yet authenticated" : "") + "); try again later");
      } else {
        std::string addr = l->tcp ? tcp_address(s) : "local";
        std::string peer = l->name + " from " + addr;
        std::shared_ptr<Session> sess;
        if (l->tls) {
          auto t = std::make_shared<StreamSession<TlsStream>>(*this, l, peer, addr, std::move(s),
                                                              *l->tls);
          t->start();
          sess = t;
        } else {
          auto p = std::make_shared<StreamSession<Socket>>(*this, l, peer, addr, std::move(s));
          p->start();
          sess = p;
        }
        slots.push_back(sess);
      }
    }
    accept_next(l);
  });
}

void ControlServer::close() {
  boost::system::error_code ec;
  sweep_timer_.cancel();
  for (auto& l : listeners_) {
    l->acceptor.close(ec);
    for (auto* v : {&l->counted, &l->pending})
      for (auto& w : *v)
        if (auto s = w.lock()) s->close();
  }
  std::error_code fec;
  if (!unix_path_.empty()) std::filesystem::remove(unix_path_, fec);
}

}  // namespace rig::daemon
