// ModbusTurntable: the register map of proto/modbus-turntable.md over
// libmodbus (TCP or RTU), as a TurntableProtocol behind the TurntableWorker.
// TCP opens a second connection, the stop link, so a stop goes on the wire
// while a request on the command link waits for an answer; RTU has one
// line and sends the stop between two requests.
#include "rig/drivers/modbus_turntable.h"

#include <modbus/modbus.h>
#include <poll.h>

#include <cerrno>
#include <cmath>
#include <mutex>

#include "rig/base/units.h"
#include "rig/drivers/error.h"
#include "rig/proto/modbus_map.h"

namespace rig::drivers {

namespace mb = proto::mb;
using proto::get_f32;
using proto::get_i64;
using proto::get_u32;
using proto::get_u64;
using proto::put_f32;
using proto::put_i64;

namespace {

bool is_exception(int err) {
  return err > MODBUS_ENOBASE && err <= EMBXGTAR;
}

/// A reply that is not the answer to the request just sent: the late answer
/// to a request that timed out (TCP: another transaction id), or a garbled
/// frame.
bool is_stale_reply(int err) {
  return err == EMBBADDATA || err == EMBBADCRC || err == EMBBADSLAVE || err == EMBBADEXC;
}

std::string exception_text(int err) {
  std::string s = std::string("slave exception: ") + modbus_strerror(err);
  if (err == EMBXSFAIL)
    s += " (motion refused: e-stop, interlock open, watchdog lapsed or axis fault)";
  if (err == EMBXILADD) s += " (address outside the register map or read-only)";
  if (err == EMBXILVAL) s += " (value out of range)";
  return s;
}

FaultCause cause_of(uint16_t code, bool limit) {
  switch (code) {
    case mb::kFaultNone:
      return limit ? FaultCause::limit : FaultCause::none;
    case mb::kFaultEstop:
      return FaultCause::estop;
    case mb::kFaultInterlock:
      return FaultCause::interlock;
    case mb::kFaultWatchdog:
      return FaultCause::watchdog;
    case mb::kFaultDrive:
      return FaultCause::drive_fault;
    case mb::kFaultFollowingError:
      return FaultCause::following_error;
    default:  // a vendor fault: a limit when the table says one is active
      return limit ? FaultCause::limit : FaultCause::other;
  }
}

std::string hex(uint32_t v) {
  char b[16];
  std::snprintf(b, sizeof b, "%08X", v);
  return b;
}

class ModbusProtocol final : public TurntableProtocol {
 public:
  ModbusProtocol(TurntableSpec spec, ModbusOptions opt)
      : spec_(std::move(spec)), opt_(opt), what_(to_string(spec_)) {}
  ~ModbusProtocol() override { close(); }

  std::string describe() const override { return what_; }

  std::string open(TurntableLink& link) override {
    link_ = &link;
    close();
    ctx_ = new_ctx();
    uint16_t id[8];
    read(mb::kRegVendor, 8, id, "read identification");
    if (id[mb::kRegProtoMajor] != mb::kProtoMajor)
      throw DriverError(what_ + ": table speaks register-map protocol " +
                        std::to_string(id[mb::kRegProtoMajor]) + "." +
                        std::to_string(id[mb::kRegProtoMinor]) + ", rigd needs " +
                        std::to_string(mb::kProtoMajor) + ".x");
    if (id[mb::kRegAxisCount] != kNumAxes)
      throw DriverError(what_ + ": table has " + std::to_string(id[mb::kRegAxisCount]) +
                        " axes, rigd needs 3");
    const uint32_t probe = get_u32(id + mb::kRegWordOrderProbe, opt_.word_order);
    if (probe != mb::kWordOrderProbe)
      throw DriverError(what_ + ": word order mismatch: configured " +
                        std::string(proto::word_order_name(opt_.word_order)) +
                        " but the table's probe reads 0x" + hex(probe) +
                        " (set the other word order)");
    char buf[64];
    std::snprintf(buf, sizeof buf, "vendor 0x%04X model %u protocol %u.%u", id[0], id[1], id[2],
                  id[3]);
    write1(mb::kRegWatchdogTimeoutMs, static_cast<uint16_t>(opt_.watchdog_timeout.count()),
           "set watchdog timeout");
    refreshed_at_ = std::chrono::steady_clock::now();
    if (std::holds_alternative<ModbusTcpSpec>(spec_)) {
      try {
        stop_ctx_ = new_ctx();  // the stop link
      } catch (const DriverError&) {
        stop_ctx_ = nullptr;  // a table with one connection: stops go between requests
      }
    }
    return buf;
  }

  void close() override {
    std::lock_guard s(stop_m_);
    std::lock_guard x(xfer_m_);
    free_ctx(stop_ctx_);
    free_ctx(ctx_);
  }

  void poll(std::chrono::steady_clock::time_point) override {
    uint16_t g[mb::kGlobalEnd - mb::kRegEstop];
    read(mb::kRegEstop, static_cast<int>(std::size(g)), g, "read global status");
    std::array<uint16_t, mb::kAxReadEnd - mb::kAxActualPos> ax[kNumAxes];
    for (int i = 0; i < kNumAxes; ++i)
      read(static_cast<uint16_t>(mb::axis_base(i) + mb::kAxActualPos),
           static_cast<int>(ax[i].size()), ax[i].data(),
           "read " + std::string(axis_name(static_cast<Axis>(i))) + " axis");
    // The watchdog wants a write at least every timeout: refresh at a tenth
    // of it, not at every poll (back-to-back polls would double the traffic).
    const auto now = std::chrono::steady_clock::now();
    if (opt_.watchdog_timeout.count() > 0 && now - refreshed_at_ >= opt_.watchdog_timeout / 10) {
      write1(mb::kRegWatchdogRefresh, ++refresh_counter_, "refresh watchdog");
      refreshed_at_ = now;
    }
    const auto o = opt_.word_order;
    auto G = [&](uint16_t reg) { return g[reg - mb::kRegEstop]; };
    TurntableState& s = reading_;
    s.estop = G(mb::kRegEstop) != 0;
    s.interlock_closed = G(mb::kRegInterlock) != 0;
    s.watchdog_lapsed = G(mb::kRegWatchdogLapsed) != 0;
    s.table_time_s =
        static_cast<double>(get_u64(&g[mb::kRegTableTimeUs - mb::kRegEstop], o)) * 1e-6;
    for (int i = 0; i < kNumAxes; ++i) {
      const uint16_t* r = ax[i].data();
      auto R = [&](uint16_t off) { return r + (off - mb::kAxActualPos); };
      AxisState& a = s.axis[i];
      a.angle_rad = mb::angle_rad_from_counts(get_i64(R(mb::kAxActualPos), o));
      a.rate_rad_s = get_f32(R(mb::kAxActualRate), o) * kDeg;
      const uint16_t b = *R(mb::kAxStatus);
      a.in_position = b & mb::kStInPosition;
      a.moving = b & mb::kStMoving;
      a.at_rate = b & mb::kStAtRate;
      a.homed = b & mb::kStHomed;
      a.limit = b & mb::kStLimit;
      a.fault = b & mb::kStFault;
      const uint16_t code = *R(mb::kAxFaultCode);
      a.fault_cause = a.fault ? cause_of(code, a.limit) : FaultCause::none;
      if (a.fault_code != code || a.fault_detail.empty() != (code == 0))
        a.fault_detail = code == 0 ? std::string() : mb::fault_code_name(code);  // on change only
      a.fault_code = code;
      const uint16_t mode = *R(mb::kAxActualMode);
      a.mode = mode == mb::kModePosition ? AxisMode::position
               : mode == mb::kModeRate   ? AxisMode::rate
                                         : AxisMode::off;
    }
    link_->publish(s, true);
  }

  void execute(const TurntableCommand& c) override {
    using K = TurntableCommand::Kind;
    const std::string step = c.name();
    const uint16_t base = mb::axis_base(static_cast<int>(c.axis));
    const auto o = opt_.word_order;
    switch (c.kind) {
      case K::position: {
        uint16_t r[6];
        put_i64(r, mb::angle_counts_from_rad(c.angle_rad), o);
        put_f32(r + 4, static_cast<float>(std::fabs(c.rate_rad_s) / kDeg), o);
        write(static_cast<uint16_t>(base + mb::kAxTargetPos), 6, r, step + ": write targets");
        write1(static_cast<uint16_t>(base + mb::kAxMode), mb::kModePosition, step + ": set mode");
        return;
      }
      case K::rate: {
        uint16_t r[2];
        put_f32(r, static_cast<float>(c.rate_rad_s / kDeg), o);
        write(static_cast<uint16_t>(base + mb::kAxTargetRate), 2, r, step + ": write target rate");
        write1(static_cast<uint16_t>(base + mb::kAxMode), mb::kModeRate, step + ": set mode");
        return;
      }
      case K::off:
        write1(static_cast<uint16_t>(base + mb::kAxMode), mb::kModeOff, step);
        return;
      case K::limits: {
        uint16_t r[4];
        put_f32(r, static_cast<float>(c.rate_rad_s / kDeg), o);
        put_f32(r + 2, static_cast<float>(c.accel_rad_s2 / kDeg), o);
        write(static_cast<uint16_t>(base + mb::kAxMaxRate), 4, r, step);
        return;
      }
      case K::stop_all:
        write1(mb::kRegGlobalCommand, mb::kCmdStopAll, step, false);
        return;
      case K::clear_faults:
        write1(mb::kRegGlobalCommand, mb::kCmdClearFaults, step);
        return;
    }
  }

  void send_stop() override {
    {
      std::lock_guard s(stop_m_);
      if (stop_ctx_) {
        errno = 0;
        if (modbus_write_register(stop_ctx_, mb::kRegGlobalCommand, mb::kCmdStopAll) == 1) return;
        const int err = errno;
        if (is_exception(err)) throw DriverError(what_ + ": stop all: " + exception_text(err));
        free_ctx(stop_ctx_);  // broken: the command link carries the stops from now on
      }
    }
    write1(mb::kRegGlobalCommand, mb::kCmdStopAll, "stop all", false);
  }

 private:
  modbus_t* new_ctx() {
    modbus_t* c = nullptr;
    if (auto* t = std::get_if<ModbusTcpSpec>(&spec_)) {
      c = modbus_new_tcp_pi(t->host.c_str(), std::to_string(t->port).c_str());
    } else {
      const auto& r = std::get<ModbusRtuSpec>(spec_);
      c = modbus_new_rtu(r.device.c_str(), r.baud, r.parity, r.data_bits, r.stop_bits);
    }
    if (!c)
      throw LinkError(what_ + ": cannot create the Modbus context: " + modbus_strerror(errno));
    modbus_set_slave(c, opt_.slave_id);
    const auto us = std::chrono::duration_cast<std::chrono::microseconds>(opt_.response_timeout);
    modbus_set_response_timeout(c, static_cast<uint32_t>(us.count() / 1000000),
                                static_cast<uint32_t>(us.count() % 1000000));
    modbus_set_error_recovery(c, MODBUS_ERROR_RECOVERY_NONE);
    if (modbus_connect(c) < 0) {
      const std::string e = modbus_strerror(errno);
      modbus_free(c);
      throw LinkError(what_ + ": cannot connect: " + e);
    }
    return c;
  }
  static void free_ctx(modbus_t*& c) {
    if (!c) return;
    modbus_close(c);
    modbus_free(c);
    c = nullptr;
  }

  /// Gets rid of late answers to requests that timed out. TCP: a fresh
  /// connection (the old one and everything queued on it are dropped; the
  /// table's settings stay). RTU: waits until the line has been quiet for a
  /// few milliseconds, dropping what arrives.
  void drop_stale_input() {
    if (std::holds_alternative<ModbusTcpSpec>(spec_)) {
      modbus_close(ctx_);
      if (modbus_connect(ctx_) < 0)
        throw LinkError(what_ + ": reconnecting after a stale reply: " + modbus_strerror(errno));
      return;
    }
    const int fd = modbus_get_socket(ctx_);
    for (int i = 0; i < 20; ++i) {
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 5) <= 0) return;
      modbus_flush(ctx_);
    }
  }

  /// One request on the command link: retries a timeout `request_retries`
  /// times and a stale reply a few times (dropping stale input first), then throws
  /// LinkError; a Modbus exception throws DriverError (the link is fine).
  /// `cancellable`: a raised stop ends the command before it writes more.
  template <class F>
  void request(const std::string& step, F&& f, bool cancellable = true) {
    constexpr int kMaxStale = 4;
    int timeouts = 0, stale = 0;
    for (;;) {
      if (cancellable && link_ && link_->stop_raised())
        throw StopRaised(what_ + ": " + step + ": cancelled by stop all");
      std::lock_guard x(xfer_m_);
      if (!ctx_) throw LinkError(what_ + ": " + step + ": not connected");
      errno = 0;
      if (f()) return;
      const int err = errno;
      if (is_exception(err)) throw DriverError(what_ + ": " + step + ": " + exception_text(err));
      if (err == ETIMEDOUT && timeouts++ < opt_.request_retries) {
        modbus_flush(ctx_);
        continue;
      }
      if (is_stale_reply(err) && stale++ < kMaxStale) {
        drop_stale_input();
        continue;
      }
      throw LinkError(what_ + ": " + step + ": " +
                      (err == ETIMEDOUT ? "no response within " +
                                              std::to_string(opt_.response_timeout.count()) + " ms"
                                        : std::string(modbus_strerror(err))));
    }
  }
  void read(uint16_t addr, int n, uint16_t* out, const std::string& step) {
    request(
        step, [&] { return modbus_read_registers(ctx_, addr, n, out) == n; }, false);
  }
  void write(uint16_t addr, int n, const uint16_t* in, const std::string& step) {
    request(step, [&] { return modbus_write_registers(ctx_, addr, n, in) == n; });
  }
  void write1(uint16_t addr, uint16_t v, const std::string& step, bool cancellable = true) {
    request(
        step, [&] { return modbus_write_register(ctx_, addr, v) == 1; }, cancellable);
  }

  TurntableSpec spec_;
  ModbusOptions opt_;
  std::string what_;
  TurntableLink* link_ = nullptr;
  std::mutex
      xfer_m_;  ///< one request at a time on ctx_ (the worker, or a stop without a stop link)
  std::mutex stop_m_;  ///< the stop lane's stop_ctx_
  modbus_t* ctx_ = nullptr;
  modbus_t* stop_ctx_ = nullptr;
  TurntableState reading_;
  uint16_t refresh_counter_ = 0;
  std::chrono::steady_clock::time_point refreshed_at_{};
};

}  // namespace

ModbusTurntable::ModbusTurntable(TurntableSpec spec, ModbusOptions opt)
    : TurntableWorker(std::make_unique<ModbusProtocol>(std::move(spec), opt), opt) {}

}  // namespace rig::drivers
