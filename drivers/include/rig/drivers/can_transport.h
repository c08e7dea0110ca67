// CAN transports behind one interface: SocketCAN raw sockets, socketcand's
// TCP protocol (client) and an in-process virtual bus for tests.
#pragma once

#include <chrono>
#include <cstddef>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "rig/drivers/transport_spec.h"
#include "rig/proto/can_frame.h"

namespace rig::drivers {

using proto::CanFrame;

class CanTransport {
 public:
  virtual ~CanTransport() = default;
  /// Queues frames for transmission. Throws DriverError if the link is down.
  virtual void send(std::span<const CanFrame> frames) = 0;
  void send(const CanFrame& f) { send(std::span<const CanFrame>(&f, 1)); }
  /// Waits up to `timeout` for frames; writes at most out.size() of them and
  /// returns how many (0 on timeout). Throws DriverError if the link is down.
  virtual size_t receive(std::span<CanFrame> out, std::chrono::milliseconds timeout) = 0;
  /// The transport string it was opened with.
  virtual std::string describe() const = 0;
  /// Frames dropped by this end (receive queue overflow, a frame with a
  /// length its format cannot have), if it can tell.
  virtual uint64_t rx_dropped() const { return 0; }
  /// Whether CAN FD frames (CanFrame::kFd) can be sent and received:
  /// socketcand and the virtual bus always; SocketCAN on an interface
  /// with the CAN FD MTU (72).
  virtual bool carries_fd() const { return true; }
  /// A condition of this link that can lose frames under load, with its
  /// fix (empty: none known). SocketCAN: a receive buffer the kernel capped.
  virtual std::string link_warning() const { return {}; }
};

/// The kernel receive buffer a SocketCAN socket asks for: about 2 s of a
/// 2 kHz FD IMU (each frame costs the kernel ~1 KiB of buffer).
inline constexpr size_t kCanRxBufferBytes = 4u << 20;
/// SocketCAN::link_warning's text for a receive buffer of `got_bytes` when
/// `asked_bytes` were asked (empty when it got them); `what` names the link.
std::string can_rx_buffer_warning(std::string_view what, size_t asked_bytes, size_t got_bytes);

/// Opens a client end of a CAN transport. Throws InputError for a bad string,
/// DriverError when the bus cannot be reached.
std::unique_ptr<CanTransport> open_can(const CanSpec& spec);
std::unique_ptr<CanTransport> open_can(std::string_view spec);

/// Socketcand client options.
struct SocketcandOptions {
  std::chrono::milliseconds connect_timeout{2000};
  std::chrono::milliseconds handshake_timeout{2000};
};
std::unique_ptr<CanTransport> open_socketcan(const SocketCanSpec& spec);
std::unique_ptr<CanTransport> open_socketcand(const SocketcandSpec& spec,
                                              const SocketcandOptions& opt = {});

/// An in-process CAN bus: every endpoint receives what the other endpoints
/// send (not its own frames), in order. Each endpoint's receive queue holds
/// `queue_frames` frames; beyond that frames are dropped and counted, as a
/// controller's receive FIFO would.
class VirtualCanBus : public std::enable_shared_from_this<VirtualCanBus> {
 public:
  /// The process-wide bus of that name (created on first use).
  static std::shared_ptr<VirtualCanBus> get(const std::string& name);
  explicit VirtualCanBus(std::string name) : name_(std::move(name)) {}
  std::unique_ptr<CanTransport> open(size_t queue_frames = 1 << 16);
  const std::string& name() const { return name_; }

 private:
  friend class VirtualEndpoint;
  struct Impl;
  std::string name_;
  std::shared_ptr<Impl> impl_ = make_impl();
  static std::shared_ptr<Impl> make_impl();
};

}  // namespace rig::drivers
