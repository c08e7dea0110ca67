// A loopback TCP proxy between rigd and one of the emulator's links, for
// the fault tests: it forwards both ways, and on request injects garbage
// bytes into the stream towards rigd (at a message boundary) or cuts the
// link (every connection closed, new ones refused) until it is restored on
// the same port.
#pragma once

#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "../loopback_port.h"

namespace rig::fault::test {

class LinkProxy {
 public:
  /// Forwards 127.0.0.1:port() to 127.0.0.1:upstream_port. `boundary`: the
  /// byte that ends a message on this link (garbage goes in after one; 0:
  /// after any chunk read from upstream).
  LinkProxy(int upstream_port, char boundary)
      : upstream_(upstream_port), boundary_(boundary), port_(rig::test_support::free_port()) {
    listen_now();
    thread_ = std::thread([this] { run(); });
  }
  ~LinkProxy() {
    stopping_ = true;
    thread_.join();
    close_all();
  }
  int port() const { return port_; }
  /// Garbage for rigd: sent once, after the next message boundary from upstream.
  void inject(std::string bytes) {
    std::lock_guard lk(m_);
    garbage_ = std::move(bytes);
  }
  /// True once the injected garbage went out.
  bool injected() {
    std::lock_guard lk(m_);
    return garbage_.empty() && injections_ > 0;
  }
  /// Cuts the link: closes every connection and refuses new ones.
  void cut() {
    std::lock_guard lk(m_);
    cut_ = true;
  }
  /// Listens again on the same port.
  void restore() {
    std::lock_guard lk(m_);
    cut_ = false;
  }
  /// Connections accepted so far.
  int accepted() const { return accepted_; }

 private:
  void listen_now() {
    lfd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    const int one = 1;
    ::setsockopt(lfd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    const sockaddr_in a = addr(port_);
    if (::bind(lfd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0 ||
        ::listen(lfd_, 8) != 0) {
      ::close(lfd_);
      lfd_ = -1;
    }
  }
  static sockaddr_in addr(int port) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    return a;
  }
  void close_all() {
    for (auto& [down, up] : pairs_) {
      ::close(down);
      ::close(up);
    }
    pairs_.clear();
    if (lfd_ >= 0) ::close(lfd_);
    lfd_ = -1;
  }
  static bool send_all(int fd, const char* p, size_t n) {
    while (n > 0) {
      const ssize_t k = ::send(fd, p, n, MSG_NOSIGNAL);
      if (k <= 0) return false;
      p += k;
      n -= static_cast<size_t>(k);
    }
    return true;
  }
  /// Forwards `n` bytes from upstream to rigd, the garbage after a boundary.
  bool to_rigd(int down, const char* b, size_t n) {
    std::string g;
    size_t split = n;
    {
      std::lock_guard lk(m_);
      if (!garbage_.empty()) {
        if (boundary_ == 0) {
          g.swap(garbage_);
        } else {
          for (size_t i = n; i-- > 0;)
            if (b[i] == boundary_) {
              split = i + 1;
              g.swap(garbage_);
              break;
            }
        }
        if (!g.empty()) ++injections_;
      }
    }
    if (!send_all(down, b, split)) return false;
    if (!g.empty() && !send_all(down, g.data(), g.size())) return false;
    return send_all(down, b + split, n - split);
  }
  void run() {
    std::vector<char> buf(65536);
    while (!stopping_) {
      bool cut;
      {
        std::lock_guard lk(m_);
        cut = cut_;
      }
      if (cut && lfd_ >= 0) close_all();
      if (!cut && lfd_ < 0) listen_now();
      std::vector<pollfd> fds;
      if (lfd_ >= 0) fds.push_back({lfd_, POLLIN, 0});
      for (auto& [down, up] : pairs_) {
        fds.push_back({down, POLLIN, 0});
        fds.push_back({up, POLLIN, 0});
      }
      if (::poll(fds.data(), fds.size(), 10) <= 0) continue;
      std::vector<int> dead;
      for (const auto& p : fds) {
        if (!(p.revents & (POLLIN | POLLHUP | POLLERR))) continue;
        if (p.fd == lfd_) {
          const int down = ::accept4(lfd_, nullptr, nullptr, SOCK_CLOEXEC);
          if (down < 0) continue;
          const int up = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
          const sockaddr_in a = addr(upstream_);
          if (::connect(up, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
            ::close(up);
            ::close(down);
            continue;
          }
          pairs_[down] = up;
          ++accepted_;
          continue;
        }
        const ssize_t n = ::recv(p.fd, buf.data(), buf.size(), 0);
        for (auto& [down, up] : pairs_) {
          if (p.fd != down && p.fd != up) continue;
          const bool ok = n > 0 && (p.fd == up ? to_rigd(down, buf.data(), static_cast<size_t>(n))
                                               : send_all(up, buf.data(), static_cast<size_t>(n)));
          if (!ok) dead.push_back(down);
        }
      }
      for (int down : dead) {
        auto it = pairs_.find(down);
        if (it == pairs_.end()) continue;
        ::close(it->first);
        ::close(it->second);
        pairs_.erase(it);
      }
    }
  }

  const int upstream_;
  const char boundary_;
  const int port_;
  int lfd_ = -1;
  std::map<int, int> pairs_;  ///< rigd's end -> the emulator's end (proxy thread only)
  std::mutex m_;
  std::string garbage_;  ///< under m_
  int injections_ = 0;   ///< under m_
  bool cut_ = false;     ///< under m_
  std::atomic<int> accepted_{0};
  std::atomic<bool> stopping_{false};
  std::thread thread_;
};

}  // namespace rig::fault::test
