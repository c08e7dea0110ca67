// SocketCAN raw transport (Linux AF_CAN, CAN_RAW).
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>

#include "net_util.h"
#include "rig/drivers/can_transport.h"
#include "rig/drivers/error.h"

namespace rig::drivers {
namespace {

class SocketCan final : public CanTransport {
 public:
  explicit SocketCan(const SocketCanSpec& spec)
      : what_("socketcan:" + spec.iface), iface_(spec.iface) {
    fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
    if (fd_ < 0) {
      const int e = errno;
      throw DriverError(
          what_ + ": cannot open a CAN socket: " + net::errno_text(e) +
          (e == EAFNOSUPPORT ? " (this kernel has no CAN support: load can, can-raw)" : ""));
    }
    const unsigned idx = if_nametoindex(spec.iface.c_str());
    if (idx == 0) {
      ::close(fd_);
      throw DriverError(what_ + ": no network interface \"" + spec.iface + "\" (ip link add dev " +
                        spec.iface + " type vcan; ip link set up " + spec.iface + ")");
    }
    // CAN FD: take FD frames when the interface carries them (MTU 72:
    // `ip link set IFACE mtu 72` for vcan); classic frames still come as
    // struct can_frame.
    ifreq ifr{};
    std::strncpy(ifr.ifr_name, spec.iface.c_str(), IFNAMSIZ - 1);
    int on = 1;
    fd_capable_ = ::ioctl(fd_, SIOCGIFMTU, &ifr) == 0 &&
                  ifr.ifr_mtu >= static_cast<int>(CANFD_MTU) &&
                  setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on) == 0;
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = static_cast<int>(idx);
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
      const int e = errno;
      ::close(fd_);
      throw DriverError(what_ + ": bind failed: " + net::errno_text(e));
    }
    // SO_RCVBUF is capped at net.core.rmem_max (208 KiB on a stock kernel,
    // ~0.1 s of a 2 kHz FD IMU); SO_RCVBUFFORCE passes it with CAP_NET_ADMIN.
    const int rcvbuf = static_cast<int>(kCanRxBufferBytes);
    if (setsockopt(fd_, SOL_SOCKET, SO_RCVBUFFORCE, &rcvbuf, sizeof rcvbuf) != 0)
      setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    int got = 0;
    socklen_t got_len = sizeof got;
    if (getsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &got, &got_len) == 0)  // the kernel doubles it
      link_warning_ = can_rx_buffer_warning(what_, kCanRxBufferBytes, static_cast<size_t>(got) / 2);
    setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on);
  }
  ~SocketCan() override { ::close(fd_); }

  void send(std::span<const CanFrame> frames) override {
    for (const auto& f : frames) {
      if (f.fd() && !fd_capable_)
        throw DriverError(what_ + ": a CAN FD frame (id 0x" + hex_id(f.id) +
                          "), but the interface carries classic CAN only (ip link set " + iface_ +
                          " mtu 72)");
      canfd_frame cf{};
      cf.can_id = f.id | (f.extended() ? CAN_EFF_FLAG : 0u) | (f.remote() ? CAN_RTR_FLAG : 0u);
      cf.len = static_cast<uint8_t>(f.data_len());
      if (f.fd()) cf.flags = f.brs() ? CANFD_BRS : 0;
      std::memcpy(cf.data, f.data.data(), cf.len);
      const size_t size = f.fd() ? CANFD_MTU : CAN_MTU;  // can_frame is canfd_frame's prefix
      for (int tries = 0;; ++tries) {
        const ssize_t w = ::write(fd_, &cf, size);
        if (w == static_cast<ssize_t>(size)) break;
        if (w < 0 && (errno == ENOBUFS || errno == EAGAIN) && tries < 1000) {
          // Transmit queue full: wait for room, as a controller would.
          pollfd p{fd_, POLLOUT, 0};
          ::poll(&p, 1, 1);
          continue;
        }
        if (w < 0 && errno == EINTR) continue;
        throw DriverError(what_ + ": write failed: " + net::errno_text(errno));
      }
    }
  }

  size_t receive(std::span<CanFrame> out, std::chrono::milliseconds timeout) override {
    if (out.empty() || !net::wait_readable(fd_, timeout)) return 0;
    size_t n = 0;
    while (n < out.size()) {
      canfd_frame cf{};
      const ssize_t r = ::recv(fd_, &cf, sizeof cf, n == 0 ? 0 : MSG_DONTWAIT);
      if (r < 0) {
        if (errno == EAGAIN || errno == EINTR) break;
        throw DriverError(what_ + ": read failed: " + net::errno_text(errno));
      }
      const bool fd = r == static_cast<ssize_t>(CANFD_MTU);
      if ((!fd && r != static_cast<ssize_t>(CAN_MTU)) || (cf.can_id & CAN_ERR_FLAG)) continue;
      if (fd ? !proto::is_fd_length(cf.len) : cf.len > CAN_MAX_DLEN) {
        ++bad_frames_;
        continue;
      }
      CanFrame& f = out[n++];
      f.flags = ((cf.can_id & CAN_EFF_FLAG) ? CanFrame::kExtended : 0) |
                ((cf.can_id & CAN_RTR_FLAG) ? CanFrame::kRemote : 0) | (fd ? CanFrame::kFd : 0) |
                ((fd && (cf.flags & CANFD_BRS)) ? CanFrame::kBrs : 0);
      f.id = cf.can_id & (f.extended() ? CAN_EFF_MASK : CAN_SFF_MASK);
      f.len = cf.len;
      std::memcpy(f.data.data(), cf.data, cf.len);
    }
    return n;
  }

  bool carries_fd() const override { return fd_capable_; }
  uint64_t rx_dropped() const override { return bad_frames_; }
  std::string describe() const override { return what_; }
  std::string link_warning() const override { return link_warning_; }

 private:
  static std::string hex_id(uint32_t id) {
    char b[12];
    std::snprintf(b, sizeof b, "%X", id);
    return b;
  }

  std::string what_, iface_, link_warning_;
  int fd_ = -1;
  bool fd_capable_ = false;
  uint64_t bad_frames_ = 0;
};

}  // namespace

std::string can_rx_buffer_warning(std::string_view what, size_t asked_bytes, size_t got_bytes) {
  if (got_bytes >= asked_bytes) return {};
  return std::string(what) + ": the kernel gave a receive buffer of " +
         std::to_string(got_bytes / 1024) + " KiB, not the " + std::to_string(asked_bytes / 1024) +
         " KiB asked (net.core.rmem_max caps it): frames are lost while rigd is starved for more "
         "than ~" +
         std::to_string(std::max<size_t>(1, got_bytes / 1024 / 2)) +
         " ms at 2 kHz; raise it (sysctl -w net.core.rmem_max=" + std::to_string(asked_bytes) +
         ", the Debian package's /lib/sysctl.d/50-rigd.conf) or give rigd CAP_NET_ADMIN";
}

std::unique_ptr<CanTransport> open_socketcan(const SocketCanSpec& spec) {
  return std::make_unique<SocketCan>(spec);
}

std::unique_ptr<CanTransport> open_can(const CanSpec& spec) {
  if (auto* s = std::get_if<SocketCanSpec>(&spec)) return open_socketcan(*s);
  if (auto* s = std::get_if<SocketcandSpec>(&spec)) return open_socketcand(*s);
  return VirtualCanBus::get(std::get<VirtualCanSpec>(spec).name)->open();
}

std::unique_ptr<CanTransport> open_can(std::string_view spec) {
  return open_can(parse_can_spec(spec));
}

}  // namespace rig::drivers
