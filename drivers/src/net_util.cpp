#include "net_util.h"

#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "rig/drivers/error.h"

namespace rig::drivers::net {

std::string errno_text(int err) {
  return std::strerror(err);
}

int tcp_connect(const std::string& host, int port, std::chrono::milliseconds timeout,
                const std::string& what) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  const std::string ps = std::to_string(port);
  if (int rc = getaddrinfo(host.c_str(), ps.c_str(), &hints, &res); rc != 0)
    throw DriverError(what + ": cannot resolve host \"" + host + "\": " + gai_strerror(rc));
  std::string last = "no address";
  for (addrinfo* ai = res; ai; ai = ai->ai_next) {
    int fd = ::socket(ai->ai_family, ai->ai_socktype | SOCK_CLOEXEC, ai->ai_protocol);
    if (fd < 0) {
      last = errno_text(errno);
      continue;
    }
    const int flags = fcntl(fd, F_GETFL);
    fcntl(fd, F_SETFL, flags | O_NONBLOCK);
    int rc = ::connect(fd, ai->ai_addr, ai->ai_addrlen);
    if (rc < 0 && errno == EINPROGRESS) {
      pollfd p{fd, POLLOUT, 0};
      rc = ::poll(&p, 1, static_cast<int>(timeout.count()));
      if (rc == 0) {
        ::close(fd);
        last = "timed out after " + std::to_string(timeout.count()) + " ms";
        continue;
      }
      int err = 0;
      socklen_t len = sizeof err;
      getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
      rc = err ? -1 : 0;
      errno = err;
    }
    if (rc < 0) {
      last = errno_text(errno);
      ::close(fd);
      continue;
    }
    fcntl(fd, F_SETFL, flags);
    int one = 1;
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    freeaddrinfo(res);
    return fd;
  }
  freeaddrinfo(res);
  throw DriverError(what + ": cannot connect to " + host + ":" + ps + ": " + last);
}

bool wait_readable(int fd, std::chrono::milliseconds timeout) {
  pollfd p{fd, POLLIN, 0};
  for (;;) {
    const int rc = ::poll(&p, 1, static_cast<int>(timeout.count()));
    if (rc < 0 && errno == EINTR) continue;
    if (rc < 0) throw DriverError("poll: " + errno_text(errno));
    return rc > 0;
  }
}

bool wait_writable(int fd, std::chrono::milliseconds timeout) {
  pollfd p{fd, POLLOUT, 0};
  for (;;) {
    const int rc = ::poll(&p, 1, static_cast<int>(timeout.count()));
    if (rc < 0 && errno == EINTR) continue;
    if (rc < 0) throw DriverError("poll: " + errno_text(errno));
    return rc > 0;
  }
}

namespace {
/// The one write loop: `put` writes what it can without blocking (-1 and
/// errno as write(2)); waits for room at most `timeout` in all.
template <class Put>
void write_within(int fd, const char* buf, size_t n, const std::string& what,
                  std::chrono::milliseconds timeout, Put put) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (n > 0) {
    const ssize_t w = put(buf, n);
    if (w < 0 && errno == EINTR) continue;
    if (w < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      const auto left =
          std::chrono::ceil<std::chrono::milliseconds>(end - std::chrono::steady_clock::now());
      if (left.count() <= 0 || !wait_writable(fd, left))
        throw DriverError(what + ": write timed out after " + std::to_string(timeout.count()) +
                          " ms (the other end takes no data)");
      continue;
    }
    if (w < 0) throw DriverError(what + ": write failed: " + errno_text(errno));
    buf += w;
    n -= static_cast<size_t>(w);
  }
}
}  // namespace

void write_all(int fd, const char* buf, size_t n, const std::string& what,
               std::chrono::milliseconds timeout) {
  write_within(fd, buf, n, what, timeout, [fd](const char* b, size_t k) {
    return ::send(fd, b, k, MSG_NOSIGNAL | MSG_DONTWAIT);
  });
}

void write_all_serial(int fd, const char* buf, size_t n, const std::string& what,
                      std::chrono::milliseconds timeout) {
  write_within(fd, buf, n, what, timeout,
               [fd](const char* b, size_t k) { return ::write(fd, b, k); });
}

}  // namespace rig::drivers::net
