// The CANopen turntable (proto/canopen-turntable.md) for the conformance
// suite: three emulated CiA 402 drives (Cia402Drives) behind a socketcand
// server on loopback; the driver connects as a socketcand client. A tap
// between the server and the drives sees what the drives receive (the
// master's quick stops), cuts the wire (the server goes away, the drives
// keep their state) and lets the table side talk to its drives.
#include <map>
#include <mutex>
#include <span>
#include <thread>
#include <vector>

#include "../loopback_port.h"
#include "conformance_sim_table.h"
#include "rig/proto/canopen.h"
#include "rig/sim/pacer.h"
#include "rig/sim/scenario.h"
#include "rig/sim/serve/can_server.h"
#include "rig/sim/serve/cia402_drives.h"
#include "rig/sim/serve/emulated_rig.h"
#include "test_util.h"

namespace rig::conformance {
namespace {

using drivers::Axis;
using drivers::CanFrame;
using drivers::FaultCause;
namespace co = proto::canopen;
using namespace std::chrono_literals;

constexpr uint8_t kNode[3] = {1, 2, 3};
constexpr uint8_t kMasterNode = 0x7F;
constexpr int kHeartbeatTimeoutMs = 500;

/// The drives' end of the bus: the socketcand server, or nothing while cut.
class Tap final : public drivers::CanTransport {
 public:
  explicit Tap(std::string serve_spec) : spec_(std::move(serve_spec)) { connect(); }
  void connect() {
    auto s = sim::serve::open_can_server(spec_);
    std::lock_guard lk(m_);
    inner_ = std::move(s);
  }
  void cut() {
    std::unique_ptr<drivers::CanTransport> gone;
    std::lock_guard lk(m_);
    gone = std::move(inner_);
  }
  /// Frames for the drives as if from another node on their bus.
  void inject(const CanFrame& f) {
    std::lock_guard lk(m_);
    injected_.push_back(f);
  }
  StopsSeen stops() const {
    std::lock_guard lk(m_);
    return stops_;
  }
  /// EMCY frames with `code` the drives sent so far.
  uint64_t emcys(uint16_t code) const {
    std::lock_guard lk(m_);
    uint64_t n = 0;
    for (const auto& [c, k] : emcy_)
      if (c == code) n += k;
    return n;
  }

  void send(std::span<const CanFrame> frames) override {
    std::lock_guard lk(m_);
    for (const auto& f : frames) {
      co::Emcy e;
      if ((f.id & 0x780) == co::kCobEmcy && co::parse_emcy(f, e)) ++emcy_[e.error_code];
    }
    if (inner_) inner_->send(frames);  // a cut wire carries nothing
  }
  size_t receive(std::span<CanFrame> out, std::chrono::milliseconds timeout) override {
    size_t n = 0;
    bool wired = false;
    {
      std::lock_guard lk(m_);
      while (!injected_.empty() && n < out.size()) {
        out[n++] = injected_.front();
        injected_.erase(injected_.begin());
      }
      wired = inner_ != nullptr;
      if (n == 0 && wired) n = inner_->receive(out, timeout);
    }
    if (n == 0 && !wired) std::this_thread::sleep_for(timeout);
    std::lock_guard lk(m_);
    for (size_t k = 0; k < n; ++k) {
      const uint32_t fn = out[k].id & 0x780;
      if ((fn == co::kCobRpdo1 || fn == co::kCobRpdo2) && out[k].len >= 2 &&
          (out[k].data[0] | out[k].data[1] << 8) == co::kCwQuickStop) {
        ++stops_.count;
        stops_.last = Clock::now();
      }
    }
    return n;
  }
  std::string describe() const override { return "tap on " + spec_; }

 private:
  std::string spec_;
  mutable std::mutex m_;
  std::unique_ptr<drivers::CanTransport> inner_;
  std::vector<CanFrame> injected_;
  StopsSeen stops_;
  std::map<uint16_t, uint64_t> emcy_;
};

class CanopenRig final : public SimTableRig {
 public:
  CanopenRig() : SimTableRig(sim::turntable_config(sim::load_scenario("paper")), 7) {}
  std::string start() override {
    pacer_.start(0.0);
    tap_ = std::make_unique<Tap>("socketcand:127.0.0.1:" + std::to_string(port_) + ":can0");
    sim::serve::Cia402Options o;
    for (int i = 0; i < 3; ++i) o.node[i] = kNode[i];
    drives_ = std::make_unique<sim::serve::Cia402Drives>(
        *tap_, table_, m_, [this] { return pacer_.sim_now(); }, o);
    drives_->start();
    return "";
  }
  std::string spec() const override {
    return "canopen:socketcand:127.0.0.1:" + std::to_string(port_) +
           ":can0:outer=1,middle=2,inner=3,hb_timeout_ms=" + std::to_string(kHeartbeatTimeoutMs);
  }
  std::string identification_contains() const override { return "CiA 402 drives"; }
  bool has_table_flags() const override { return false; }
  std::chrono::milliseconds watchdog_timeout() const override {
    return std::chrono::milliseconds(kHeartbeatTimeoutMs);  // the drives' consumer time
  }

  // estop(): SimTableRig's; each drive then faults with EMCY 0x5441 (enable input).
  std::string interlock(bool) override {
    return "CiA 402 drives have no door-interlock input: rigd reads the interlock from its GPIO "
           "lines (gpio.h), not from a CANopen table";
  }
  std::string mute_axis(Axis a) override {
    drives_->silence(static_cast<int>(a));
    return "";
  }
  std::string drop_link() override {
    tap_->cut();
    return "";
  }
  std::string restore_link() override {
    tap_->connect();
    return "";
  }
  std::string raise_fault(Axis a, FaultCause cause, uint16_t& raw_code) override {
    const int i = static_cast<int>(a);
    if (cause == FaultCause::drive_fault) {
      raw_code = 0x4310;  // excess temperature (drive)
      drives_->raise_fault(i, raw_code);
      return "";
    }
    if (cause == FaultCause::limit) {
      raw_code = co::kEmcySoftwareLimit;  // the drive's report of the table's soft limit
      std::lock_guard lk(m_);
      table_.turntable().inject_fault(i, sim::kFaultSoftLimit);
      return "";
    }
    return "the emulated CiA 402 drives raise drive faults and limits only";
  }
  std::string lapse_watchdog() override {
    // Each drive's heartbeat consumer (0x1016:01) is set to 1 ms from the
    // table side: the master's heartbeat (every 50 ms) is late at once, the
    // drive faults EMCY 0x8130. Then the consumer time is set back.
    const uint64_t before = tap_->emcys(co::kEmcyHeartbeat);
    for (uint8_t n : kNode)
      tap_->inject(co::sdo_download_request(n, 0x1016, 1, (uint32_t{kMasterNode} << 16) | 1u, 4));
    const bool lapsed =
        test::wait_for([&] { return tap_->emcys(co::kEmcyHeartbeat) >= before + 3; }, 2s);
    for (uint8_t n : kNode)
      tap_->inject(co::sdo_download_request(
          n, 0x1016, 1, (uint32_t{kMasterNode} << 16) | uint32_t{kHeartbeatTimeoutMs}, 4));
    return lapsed ? "" : "the drives sent no EMCY 0x8130 within 2 s of a 1 ms consumer time";
  }
  StopsSeen stops_seen() override { return tap_->stops(); }

 private:
  int port_ = test_support::free_port();
  sim::Pacer pacer_{50.0};  ///< 50 simulated s per wall s
  std::unique_ptr<Tap> tap_;
  std::unique_ptr<sim::serve::Cia402Drives> drives_;
};

const ConformanceRigRegistrar kCanopen("canopen", [] { return std::make_unique<CanopenRig>(); });

}  // namespace
}  // namespace rig::conformance
