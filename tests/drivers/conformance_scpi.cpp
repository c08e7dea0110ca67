// The SCPI turntable (proto/scpi-turntable.md) for the conformance suite:
// the emulated table (SimTable) behind the SCPI server (scpi_serve.h), on
// loopback TCP ("scpi_tcp") and on a socat pty pair ("scpi_serial").
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <mutex>

#include "../loopback_port.h"
#include "conformance_sim_table.h"
#include "rig/drivers/scpi_turntable.h"
#include "rig/proto/modbus_map.h"
#include "rig/sim/serve/emulated_rig.h"
#include "rig/sim/serve/scpi_serve.h"
#include "test_util.h"

namespace rig::conformance {
namespace {

using drivers::Axis;
using drivers::FaultCause;
using namespace std::chrono_literals;

/// What both SCPI rigs share: the table, the server and the hooks.
class ScpiRig : public SimTableRig {
 public:
  std::string identification_contains() const override { return "rig-scpi-turntable/1"; }
  bool has_table_flags() const override { return true; }
  std::chrono::milliseconds watchdog_timeout() const override {
    return drivers::ScpiOptions{}.watchdog_timeout;  // what open_turntable arms
  }
  std::string mute_axis(Axis a) override {
    sim::serve::ScpiFault f;
    f.kind = sim::serve::ScpiFault::Kind::silence;
    f.axis = static_cast<int>(a);
    serve_->apply(f);
    return "";
  }
  /// The server stops (TCP: its connections close; serial: nobody reads
  /// the line) and comes back with the table's state.
  std::string drop_link() override {
    serve_->stop();
    return "";
  }
  std::string restore_link() override {
    serve_->start();
    return "";
  }
  std::string raise_fault(Axis a, FaultCause cause, uint16_t& raw_code) override {
    // The emulated table reports the sim's soft limit as code 6 (travel limit).
    const int sim_code = cause == FaultCause::drive_fault ? proto::mb::kFaultDrive
                         : cause == FaultCause::limit     ? sim::kFaultSoftLimit
                                                          : 0;
    if (sim_code == 0) return "the emulated SCPI table raises drive faults and limits only";
    std::lock_guard lk(m_);
    table_.turntable().inject_fault(static_cast<int>(a), sim_code);
    raw_code = cause == FaultCause::limit ? 6 : static_cast<uint16_t>(sim_code);
    return "";
  }
  std::string lapse_watchdog() override {
    serve_->stall_for(static_cast<int>(watchdog_timeout().count()) + 300);
    return "";
  }
  StopsSeen stops_seen() override {
    const auto s = serve_->stops();
    return {s.count, s.last};
  }

 protected:
  void start_server(const std::string& serve_spec) {
    serve_ = std::make_unique<sim::serve::ScpiServe>(serve_spec, table_, m_, [this] {
      return kTimeScale * std::chrono::duration<double>(Clock::now() - t0_).count();
    });
    serve_->start();
  }
  static constexpr double kTimeScale = 20.0;  ///< simulated s per wall s
  Clock::time_point t0_ = Clock::now();
  std::unique_ptr<sim::serve::ScpiServe> serve_;
};

class ScpiTcpRig final : public ScpiRig {
 public:
  std::string start() override {
    start_server(spec_);
    return "";
  }
  std::string spec() const override { return spec_; }

 private:
  std::string spec_ = "scpi-tcp:127.0.0.1:" + std::to_string(test_support::free_port());
};

/// A socat pty pair, the server on one end, the driver on the other.
class ScpiSerialRig final : public ScpiRig {
 public:
  ~ScpiSerialRig() override { serve_.reset(); }
  std::string start() override {
    if (std::string why = pty_.start(); !why.empty()) return why;
    start_server("scpi-serial:" + pty_.a() + ":115200");
    return "";
  }
  std::string spec() const override { return "scpi-serial:" + pty_.b() + ":115200"; }

 private:
  test::PtyPair pty_{"rig-conformance-scpi"};
};

const ConformanceRigRegistrar kTcp("scpi_tcp", [] { return std::make_unique<ScpiTcpRig>(); });
const ConformanceRigRegistrar kSerial("scpi_serial",
                                      [] { return std::make_unique<ScpiSerialRig>(); });

}  // namespace
}  // namespace rig::conformance
