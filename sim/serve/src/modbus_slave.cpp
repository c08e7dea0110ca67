#include "rig/sim/serve/modbus_slave.h"

#include <thread>

#include <modbus/modbus.h>
#include <sys/select.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <set>

#include "rig/base/units.h"
#include "rig/drivers/error.h"
#include "rig/proto/modbus_map.h"

namespace rig::sim::serve {

namespace mb = proto::mb;
using drivers::DriverError;

namespace {
constexpr int kMapSize = 400;

bool writable(int reg) {
  if (reg == mb::kRegWatchdogTimeoutMs || reg == mb::kRegWatchdogRefresh ||
      reg == mb::kRegGlobalCommand)
    return true;
  for (int a = 0; a < 3; ++a) {
    const int off = reg - mb::axis_base(a);
    if (off >= 0 && off < mb::kAxCommandEnd) return true;
  }
  return false;
}
}  // namespace

struct ModbusSlave::Impl {
  ModbusSlave& self;
  TableBackend& table;
  std::mutex& table_mutex;
  std::function<double()> sim_now;
  drivers::TurntableSpec spec;
  SlaveOptions opt;
  std::string what;
  modbus_t* ctx = nullptr;
  modbus_mapping_t* map = nullptr;
  int listen_fd = -1;
  std::set<int> clients;
  std::thread thread;
  std::atomic<bool> stopping{false};
  const double t0_wall = now_wall();
  uint16_t wd_timeout_ms = 0;
  double wd_last_s = 0;
  bool wd_lapsed = false;

  static double now_wall() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }

  Impl(ModbusSlave& s, TableBackend& t, std::mutex& m, std::function<double()> now,
       drivers::TurntableSpec sp, SlaveOptions o)
      : self(s),
        table(t),
        table_mutex(m),
        sim_now(std::move(now)),
        spec(std::move(sp)),
        opt(o),
        what(drivers::to_string(spec)) {}

  ~Impl() {
    stop();
    if (map) modbus_mapping_free(map);
    if (ctx) {
      modbus_close(ctx);
      modbus_free(ctx);
    }
  }

  void stop() {
    stopping = true;
    if (thread.joinable()) thread.join();
    for (int fd : clients) ::close(fd);
    clients.clear();
    if (listen_fd >= 0) ::close(listen_fd);
    listen_fd = -1;
  }

  void start() {
    map = modbus_mapping_new(0, 0, kMapSize, 0);
    if (auto* t = std::get_if<drivers::ModbusTcpSpec>(&spec)) {
      ctx = modbus_new_tcp(t->host.c_str(), t->port);
      if (!ctx) throw DriverError(what + ": bad listen address (use an IPv4 address)");
      listen_fd = modbus_tcp_listen(ctx, 8);
      if (listen_fd < 0)
        throw DriverError(what + ": cannot listen: " + std::string(modbus_strerror(errno)));
    } else {
      const auto& r = std::get<drivers::ModbusRtuSpec>(spec);
      ctx = modbus_new_rtu(r.device.c_str(), r.baud, r.parity, r.data_bits, r.stop_bits);
      if (!ctx) throw DriverError(what + ": cannot create the RTU context");
      modbus_set_slave(ctx, opt.slave_id);
      if (modbus_connect(ctx) < 0)
        throw DriverError(what +
                          ": cannot open the device: " + std::string(modbus_strerror(errno)));
    }
    refresh_map();
    thread = std::thread([this] { run(); });
  }

  void refresh_map() {
    std::lock_guard lk(table_mutex);
    const double t = sim_now();
    if (t > table.now_s()) table.advance_to(t);
    uint16_t* r = map->tab_registers;
    const auto o = opt.word_order;
    r[mb::kRegVendor] = mb::kVendorRig;
    r[mb::kRegModel] = mb::kModelEmulator;
    r[mb::kRegProtoMajor] = mb::kProtoMajor;
    r[mb::kRegProtoMinor] = mb::kProtoMinor;
    r[mb::kRegAxisCount] = 3;
    r[mb::kRegAngleBits] = 32;
    proto::put_u32(r + mb::kRegWordOrderProbe, mb::kWordOrderProbe, o);
    r[mb::kRegEstop] = table.estop();
    r[mb::kRegInterlock] = table.interlock_closed();
    r[mb::kRegWatchdogTimeoutMs] = wd_timeout_ms;
    r[mb::kRegWatchdogLapsed] = wd_lapsed;
    r[mb::kRegGlobalCommand] = 0;
    uint16_t g = 0;
    if (table.estop()) g |= mb::kGlobEstop;
    if (!table.interlock_closed()) g |= mb::kGlobInterlockOpen;
    if (wd_lapsed) g |= mb::kGlobWatchdogLapsed;
    proto::put_u64(r + mb::kRegTableTimeUs,
                   static_cast<uint64_t>(std::llround(table.now_s() * 1e6)), o);
    for (int a = 0; a < 3; ++a) {
      uint16_t* b = r + mb::axis_base(a);
      const AxisReading ar = table.axis(a);
      proto::put_i64(b + mb::kAxActualPos, mb::angle_counts_from_rad(ar.angle_rad), o);
      proto::put_f32(b + mb::kAxActualRate, static_cast<float>(ar.rate_rad_s / kDeg), o);
      b[mb::kAxStatus] = ar.status_bits;
      b[mb::kAxFaultCode] = ar.fault_code;
      b[mb::kAxActualMode] = ar.mode;
      if (ar.status_bits & mb::kStFault) g |= mb::kGlobAnyFault;
      if (proto::get_f32(b + mb::kAxMaxRate, o) == 0.0f) {  // power-on defaults
        proto::put_f32(b + mb::kAxMaxRate, 20.0f, o);
        proto::put_f32(b + mb::kAxMaxAccel, 10.0f, o);
      }
    }
    r[mb::kRegGlobalStatus] = g;
  }

  void check_watchdog() {
    if (wd_timeout_ms == 0 || wd_lapsed) return;
    if (now_wall() - wd_last_s > wd_timeout_ms * 1e-3) {
      wd_lapsed = true;
      std::lock_guard lk(table_mutex);
      table.stop_all(mb::kFaultWatchdog);
    }
  }

  /// Applies a write request; returns 0 or a Modbus exception code.
  int apply_write(const uint8_t* req, int hdr) {
    const int fc = req[hdr];
    const int addr = req[hdr + 1] << 8 | req[hdr + 2];
    int count = 1;
    const uint8_t* vals = req + hdr + 3;
    if (fc == MODBUS_FC_WRITE_MULTIPLE_REGISTERS) {
      count = req[hdr + 3] << 8 | req[hdr + 4];
      vals = req + hdr + 6;
    }
    if (addr + count > kMapSize) return MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS;
    for (int i = 0; i < count; ++i)
      if (!writable(addr + i)) return MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS;
    // The registers as they will be after the write.
    uint16_t nr[kMapSize];
    std::memcpy(nr, map->tab_registers, sizeof nr);
    for (int i = 0; i < count; ++i)
      nr[addr + i] = static_cast<uint16_t>(vals[2 * i] << 8 | vals[2 * i + 1]);
    auto written = [&](int reg) { return reg >= addr && reg < addr + count; };
    const auto o = opt.word_order;
    wd_last_s = now_wall();  // any write refreshes the watchdog
    if (written(mb::kRegWatchdogTimeoutMs)) wd_timeout_ms = nr[mb::kRegWatchdogTimeoutMs];
    std::lock_guard lk(table_mutex);
    if (written(mb::kRegGlobalCommand)) {
      const uint16_t c = nr[mb::kRegGlobalCommand];
      if (c == mb::kCmdStopAll)
        table.stop_all(0);
      else if (c == mb::kCmdClearFaults) {
        wd_lapsed = false;
        table.clear_faults();
      } else if (c != mb::kCmdNone)
        return MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
    }
    for (int a = 0; a < 3; ++a) {
      const uint16_t* b = nr + mb::axis_base(a);
      const int base = mb::axis_base(a);
      if (written(base + mb::kAxMaxRate) || written(base + mb::kAxMaxAccel)) {
        if (table.set_limits(a, proto::get_f32(b + mb::kAxMaxRate, o) * kDeg,
                             proto::get_f32(b + mb::kAxMaxAccel, o) * kDeg) != Refusal::none)
          return MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
      }
      if (!written(base + mb::kAxMode)) continue;
      const uint16_t mode = b[mb::kAxMode];
      Refusal r = Refusal::none;
      if (mode == mb::kModeOff) {
        table.command_off(a);
      } else if (wd_lapsed) {
        r = Refusal::not_permitted;
      } else if (mode == mb::kModePosition) {
        r = table.command_position(
            a, mb::angle_rad_from_counts(proto::get_i64(b + mb::kAxTargetPos, o)),
            proto::get_f32(b + mb::kAxTargetRate, o) * kDeg);
      } else if (mode == mb::kModeRate) {
        r = table.command_rate(a, proto::get_f32(b + mb::kAxTargetRate, o) * kDeg);
      } else {
        r = Refusal::bad_value;
      }
      if (r == Refusal::bad_value) return MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
      if (r == Refusal::not_permitted) return MODBUS_EXCEPTION_SLAVE_OR_SERVER_FAILURE;
    }
    return 0;
  }

  /// A write request touching the block of an axis muted by mute_axis().
  bool writes_muted_axis(const uint8_t* req, int hdr) const {
    const unsigned muted = self.muted_axes_.load();
    const int fc = req[hdr];
    if (!muted ||
        (fc != MODBUS_FC_WRITE_SINGLE_REGISTER && fc != MODBUS_FC_WRITE_MULTIPLE_REGISTERS))
      return false;
    const int addr = req[hdr + 1] << 8 | req[hdr + 2];
    const int count =
        fc == MODBUS_FC_WRITE_MULTIPLE_REGISTERS ? req[hdr + 3] << 8 | req[hdr + 4] : 1;
    for (int a = 0; a < 3; ++a)
      if ((muted & (1u << a)) && addr < mb::axis_base(a) + mb::kAxisBlockSize &&
          addr + count > mb::axis_base(a))
        return true;
    return false;
  }

  /// Answers one received request.
  void answer(const uint8_t* req, int len) {
    self.requests_++;
    if (self.drop_.load() > 0) {
      self.drop_--;
      return;
    }
    const int hdr = modbus_get_header_length(ctx);
    const int fc = req[hdr];
    if (writes_muted_axis(req, hdr)) return;
    refresh_map();
    int exc = 0;
    if (fc == MODBUS_FC_READ_HOLDING_REGISTERS) {
      const int addr = req[hdr + 1] << 8 | req[hdr + 2];
      const int n = req[hdr + 3] << 8 | req[hdr + 4];
      if (n < 1 || addr + n > kMapSize) exc = MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS;
    } else if (fc == MODBUS_FC_WRITE_SINGLE_REGISTER || fc == MODBUS_FC_WRITE_MULTIPLE_REGISTERS) {
      exc = apply_write(req, hdr);
    } else {
      exc = MODBUS_EXCEPTION_ILLEGAL_FUNCTION;
    }
    if (exc) {
      self.exceptions_++;
      modbus_reply_exception(ctx, req, static_cast<unsigned>(exc));
      return;
    }
    modbus_reply(ctx, req, len, map);
    if (fc != MODBUS_FC_READ_HOLDING_REGISTERS) refresh_map();
  }

  void run() {
    uint8_t req[MODBUS_TCP_MAX_ADU_LENGTH];
    const bool tcp = listen_fd >= 0;
    while (!stopping) {
      if (const int ms = self.stall_ms_.exchange(0); ms > 0)
        std::this_thread::sleep_for(std::chrono::milliseconds(ms));
      check_watchdog();
      refresh_map();  // the table runs on even when nobody asks
      fd_set rd;
      FD_ZERO(&rd);
      int maxfd = -1;
      auto add = [&](int fd) {
        FD_SET(fd, &rd);
        maxfd = std::max(maxfd, fd);
      };
      if (tcp) {
        add(listen_fd);
        for (int fd : clients) add(fd);
      } else {
        add(modbus_get_socket(ctx));
      }
      timeval tv{0, 10000};
      const int rc = ::select(maxfd + 1, &rd, nullptr, nullptr, &tv);
      if (rc <= 0) continue;
      if (tcp && FD_ISSET(listen_fd, &rd)) {
        int lfd = listen_fd;
        const int fd = modbus_tcp_accept(ctx, &lfd);
        if (fd >= 0) clients.insert(fd);
      }
      if (tcp) {
        for (auto it = clients.begin(); it != clients.end();) {
          const int fd = *it;
          if (!FD_ISSET(fd, &rd)) {
            ++it;
            continue;
          }
          modbus_set_socket(ctx, fd);
          const int n = modbus_receive(ctx, req);
          if (n > 0) {
            answer(req, n);
            ++it;
          } else if (n == 0) {
            ++it;  // not for us / ignored
          } else {
            ::close(fd);
            it = clients.erase(it);
          }
        }
      } else if (FD_ISSET(modbus_get_socket(ctx), &rd)) {
        const int n = modbus_receive(ctx, req);
        if (n > 0)
          answer(req, n);
        else if (n < 0)
          modbus_flush(ctx);
      }
    }
  }
};

ModbusSlave::ModbusSlave(TableBackend& table, std::mutex& m, std::function<double()> now,
                         drivers::TurntableSpec spec, SlaveOptions opt)
    : impl_(std::make_unique<Impl>(*this, table, m, std::move(now), std::move(spec), opt)) {}
ModbusSlave::~ModbusSlave() = default;
void ModbusSlave::start() {
  impl_->start();
}
void ModbusSlave::stop() {
  impl_->stop();
}

}  // namespace rig::sim::serve
