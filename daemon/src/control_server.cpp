#include "rig/daemon/control_server.h"

#include <spdlog/spdlog.h>
#include <sys/stat.h>

#include <boost/asio/basic_socket_acceptor.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/local/stream_protocol.hpp>
#include <boost/asio/read_until.hpp>
#include <boost/asio/write.hpp>
#include <filesystem>

#include "rig/daemon/version.h"

namespace rig::daemon {

namespace asio = boost::asio;
using json = nlohmann::json;

namespace {
constexpr size_t kMaxQueued = 512;  // lines waiting for a slow peer
constexpr size_t kMaxSessions = 64;

bool same_token(const std::string& a, const std::string& b) {
  // Constant time in the token's length.
  unsigned char d = a.size() == b.size() ? 0 : 1;
  for (size_t i = 0; i < b.size(); ++i)
    d |= static_cast<unsigned char>((i < a.size() ? a[i] : 0) ^ b[i]);
  return d == 0;
}
}  // namespace

json error_reply(const std::string& code, const std::string& message) {
  return {{"ok", false}, {"error", code}, {"message", message}};
}

Session::Session(Socket s, bool need_token, const std::string& token, RequestHandler& handler,
                 std::string peer)
    : sock_(std::move(s)),
      need_token_(need_token),
      token_(token),
      handler_(handler),
      peer_(std::move(peer)),
      buf_(kMaxRequestLine) {}

void Session::start(const json& banner) {
  send(banner);
  read_next();
}

void Session::read_next() {
  auto self = shared_from_this();
  asio::async_read_until(sock_, buf_, '\n', [self](boost::system::error_code ec, size_t n) {
    if (!self->open_) return;
    if (ec == asio::error::not_found) {
      json r = error_reply("line_too_long", "request line longer than " +
                                                std::to_string(kMaxRequestLine) +
                                                " bytes; connection closed");
      self->close_after_write_ = true;
      self->send(r);
      return;
    }
    if (ec) {
      self->close();
      return;
    }
    std::string line(asio::buffers_begin(self->buf_.data()),
                     asio::buffers_begin(self->buf_.data()) + static_cast<std::ptrdiff_t>(n));
    self->buf_.consume(n);
    self->on_line(std::move(line));
    if (self->open_) self->read_next();
  });
}

void Session::on_line(std::string line) {
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
  if (line.empty()) return;
  json req = json::parse(line, nullptr, false);
  json id;
  if (req.is_object() && req.contains("id")) id = req["id"];
  json reply;
  if (req.is_discarded() || !req.is_object()) {
    reply = error_reply("bad_request",
                        "not a JSON object; send one object per line, e.g. "
                        "{\"cmd\":\"status\"}");
  } else if (!req.contains("cmd") || !req["cmd"].is_string()) {
    reply = error_reply("bad_request", "missing \"cmd\" (a string)");
  } else if (need_token_ && (!req.contains("token") || !req["token"].is_string() ||
                             !same_token(req["token"].get<std::string>(), token_))) {
    reply = error_reply("unauthorized", "TCP requests must carry \"token\" from the token file");
    spdlog::warn("control: unauthenticated request from {}", peer_);
  } else {
    try {
      reply = handler_(req, shared_from_this());
    } catch (const std::exception& e) {
      reply = error_reply("internal", e.what());
    }
  }
  if (!id.is_null()) reply["id"] = id;
  send(reply);
}

void Session::send(const json& j) {
  if (!open_) return;
  if (out_.size() >= kMaxQueued) {
    spdlog::warn("control: {} is not reading; closing", peer_);
    close();
    return;
  }
  out_.push_back(j.dump(-1, ' ', false, json::error_handler_t::replace) + "\n");
  if (!writing_) write_next();
}

void Session::write_next() {
  if (out_.empty()) {
    writing_ = false;
    if (close_after_write_) close();
    return;
  }
  writing_ = true;
  auto self = shared_from_this();
  asio::async_write(sock_, asio::buffer(out_.front()),
                    [self](boost::system::error_code ec, size_t) {
                      if (ec) {
                        self->close();
                        return;
                      }
                      self->out_.pop_front();
                      self->write_next();
                    });
}

void Session::close() {
  if (!open_) return;
  open_ = false;
  boost::system::error_code ec;
  sock_.shutdown(Socket::shutdown_both, ec);
  sock_.close(ec);
}

struct ControlServer::Listener {
  explicit Listener(asio::io_context& io) : acceptor(io) {}
  asio::basic_socket_acceptor<asio::generic::stream_protocol> acceptor;
  bool tcp = false;
  std::string name;
};

ControlServer::ControlServer(asio::io_context& io, RequestHandler handler, std::string token)
    : io_(io), handler_(std::move(handler)), token_(std::move(token)) {}

json ControlServer::banner(bool tcp) const {
  return {{"rigd", kVersion},
          {"protocol", kProtocol},
          {"auth", tcp ? "token" : "none"},
          {"max_line", kMaxRequestLine}};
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
    l->acceptor.bind(ep);
    l->acceptor.listen();
  } catch (const boost::system::system_error& e) {
    throw std::runtime_error("control socket " + path + ": " + e.what());
  }
  ::chmod(path.c_str(), 0660);
  unix_path_ = path;
  listeners_.push_back(l);
  accept_next(l);
}

unsigned short ControlServer::listen_tcp(const std::string& host, unsigned short port) {
  auto l = std::make_shared<Listener>(io_);
  l->tcp = true;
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
  l->name = "tcp:" + host + ":" + std::to_string(port);
  listeners_.push_back(l);
  accept_next(l);
  return port;
}

void ControlServer::accept_next(const std::shared_ptr<Listener>& l) {
  l->acceptor.async_accept([this, l](boost::system::error_code ec, Session::Socket s) {
    if (ec == asio::error::operation_aborted || !l->acceptor.is_open()) return;
    if (!ec) {
      std::erase_if(sessions_, [](const std::weak_ptr<Session>& w) {
        auto p = w.lock();
        return !p || !p->open();
      });
      if (sessions_.size() >= kMaxSessions) {
        boost::system::error_code ig;
        const std::string line = error_reply("busy", "too many control connections").dump() + "\n";
        asio::write(s, asio::buffer(line), ig);
        s.close(ig);
      } else {
        auto sess = std::make_shared<Session>(std::move(s), l->tcp, token_, handler_, l->name);
        sessions_.push_back(sess);
        sess->start(banner(l->tcp));
      }
    }
    accept_next(l);
  });
}

void ControlServer::close() {
  boost::system::error_code ec;
  for (auto& l : listeners_) l->acceptor.close(ec);
  for (auto& w : sessions_)
    if (auto s = w.lock()) s->close();
  std::error_code fec;
  if (!unix_path_.empty()) std::filesystem::remove(unix_path_, fec);
}

}  // namespace rig::daemon
