#include <algorithm>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <vector>

#include "rig/drivers/can_transport.h"
#include "rig/drivers/error.h"

namespace rig::drivers {

struct VirtualCanBus::Impl {
  struct Queue {
    std::deque<CanFrame> q;
    size_t cap = 0;
    uint64_t dropped = 0;
    std::condition_variable cv;
  };
  std::mutex m;
  std::vector<std::shared_ptr<Queue>> endpoints;
};

std::shared_ptr<VirtualCanBus::Impl> VirtualCanBus::make_impl() {
  return std::make_shared<Impl>();
}

std::shared_ptr<VirtualCanBus> VirtualCanBus::get(const std::string& name) {
  static std::mutex m;
  static std::map<std::string, std::weak_ptr<VirtualCanBus>> buses;
  std::lock_guard lk(m);
  auto& w = buses[name];
  auto bus = w.lock();
  if (!bus) {
    bus = std::make_shared<VirtualCanBus>(name);
    w = bus;
  }
  return bus;
}

class VirtualEndpoint final : public CanTransport {
 public:
  VirtualEndpoint(std::shared_ptr<VirtualCanBus> bus, size_t cap) : bus_(std::move(bus)) {
    me_ = std::make_shared<VirtualCanBus::Impl::Queue>();
    me_->cap = cap;
    std::lock_guard lk(bus_->impl_->m);
    bus_->impl_->endpoints.push_back(me_);
  }
  ~VirtualEndpoint() override {
    auto& impl = *bus_->impl_;
    std::lock_guard lk(impl.m);
    std::erase(impl.endpoints, me_);
  }
  void send(std::span<const CanFrame> frames) override {
    auto& impl = *bus_->impl_;
    std::lock_guard lk(impl.m);
    for (auto& ep : impl.endpoints) {
      if (ep == me_) continue;
      for (const auto& f : frames) {
        if (ep->q.size() >= ep->cap) {
          ++ep->dropped;
          continue;
        }
        ep->q.push_back(f);
      }
      ep->cv.notify_all();
    }
  }
  size_t receive(std::span<CanFrame> out, std::chrono::milliseconds timeout) override {
    auto& impl = *bus_->impl_;
    std::unique_lock lk(impl.m);
    me_->cv.wait_for(lk, timeout, [&] { return !me_->q.empty(); });
    const size_t n = std::min(out.size(), me_->q.size());
    std::copy_n(me_->q.begin(), n, out.begin());
    me_->q.erase(me_->q.begin(), me_->q.begin() + static_cast<std::ptrdiff_t>(n));
    return n;
  }
  std::string describe() const override { return "virtual:" + bus_->name(); }
  uint64_t rx_dropped() const override {
    std::lock_guard lk(bus_->impl_->m);
    return me_->dropped;
  }

 private:
  std::shared_ptr<VirtualCanBus> bus_;
  std::shared_ptr<VirtualCanBus::Impl::Queue> me_;
};

std::unique_ptr<CanTransport> VirtualCanBus::open(size_t queue_frames) {
  return std::make_unique<VirtualEndpoint>(shared_from_this(), queue_frames);
}

}  // namespace rig::drivers
