#include "rig/drivers/modbus_turntable.h"

#include <modbus/modbus.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>

#include "rig/calib/units.h"
#include "rig/drivers/canopen_turntable.h"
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

std::string_view axis_name(Axis a) {
  switch (a) {
    case Axis::outer:
      return "outer";
    case Axis::middle:
      return "middle";
    case Axis::inner:
      return "inner";
  }
  return "?";
}

std::string AxisState::fault_text() const {
  return fault_detail.empty() ? mb::fault_code_name(fault_code) : fault_detail;
}

namespace {

/// The table answered with a Modbus exception: the link is fine.
struct ModbusException : DriverError {
  using DriverError::DriverError;
};
/// The link failed (timeout, reset, CRC): reconnect.
struct LinkError : DriverError {
  using DriverError::DriverError;
};

bool is_exception(int err) {
  return err > MODBUS_ENOBASE && err <= EMBXGTAR;
}

std::string exception_text(int err) {
  std::string s = std::string("slave exception: ") + modbus_strerror(err);
  if (err == EMBXSFAIL)
    s += " (motion refused: e-stop, interlock open, watchdog lapsed or axis fault)";
  if (err == EMBXILADD) s += " (address outside the register map or read-only)";
  if (err == EMBXILVAL) s += " (value out of range)";
  return s;
}

struct Cmd {
  std::string what;
  std::function<void()> op;
  Completion done;
};

}  // namespace

struct ModbusTurntable::Impl {
  TurntableSpec spec;
  ModbusOptions opt;
  std::string what;

  mutable std::mutex m;
  std::condition_variable cv;
  std::deque<Cmd> queue;
  bool stopping = false;
  bool started = false;
  bool poll_changed = false;        ///< set_poll_period() wakes the worker (under m)
  std::atomic<bool> urgent{false};  ///< a priority command (stop) waits: cut the poll short
  TurntableState st;
  std::string ident;
  std::function<void(const TurntableState&)> state_cb;
  std::thread worker;

  std::atomic<int64_t> poll_us{0};  ///< poll period (wall us); set_poll_period() changes it
  modbus_t* ctx = nullptr;          // worker thread only (and connect() before it starts)
  uint16_t refresh_counter = 0;
  std::chrono::steady_clock::time_point refreshed_at{};  ///< last watchdog refresh (worker)

  Impl(TurntableSpec s, ModbusOptions o) : spec(std::move(s)), opt(o), what(to_string(spec)) {
    poll_us = std::chrono::duration_cast<std::chrono::microseconds>(opt.poll_period).count();
  }

  ~Impl() {
    {
      std::lock_guard lk(m);
      stopping = true;
    }
    cv.notify_all();
    if (worker.joinable()) worker.join();
    close_ctx();
  }

  void close_ctx() {
    if (ctx) {
      modbus_close(ctx);
      modbus_free(ctx);
      ctx = nullptr;
    }
  }

  // ---- requests (worker thread) ---------------------------------------------
  template <class F>
  void request(const std::string& step, F&& f) {
    for (int attempt = 0;; ++attempt) {
      errno = 0;
      if (f()) return;
      const int err = errno;
      if (is_exception(err)) throw ModbusException(what + ": " + step + ": " + exception_text(err));
      if (err == ETIMEDOUT && attempt < opt.request_retries) {
        modbus_flush(ctx);
        continue;
      }
      throw LinkError(what + ": " + step + ": " +
                      (err == ETIMEDOUT ? "no response within " +
                                              std::to_string(opt.response_timeout.count()) + " ms"
                                        : std::string(modbus_strerror(err))));
    }
  }
  void read(uint16_t addr, int n, uint16_t* out, const std::string& step) {
    request(step, [&] { return modbus_read_registers(ctx, addr, n, out) == n; });
  }
  void write(uint16_t addr, int n, const uint16_t* in, const std::string& step) {
    request(step, [&] { return modbus_write_registers(ctx, addr, n, in) == n; });
  }
  void write1(uint16_t addr, uint16_t v, const std::string& step) {
    request(step, [&] { return modbus_write_register(ctx, addr, v) == 1; });
  }

  // ---- connection -------------------------------------------------------------
  void open_ctx() {
    close_ctx();
    if (auto* t = std::get_if<ModbusTcpSpec>(&spec)) {
      ctx = modbus_new_tcp_pi(t->host.c_str(), std::to_string(t->port).c_str());
    } else {
      const auto& r = std::get<ModbusRtuSpec>(spec);
      ctx = modbus_new_rtu(r.device.c_str(), r.baud, r.parity, r.data_bits, r.stop_bits);
    }
    if (!ctx)
      throw LinkError(what + ": cannot create the Modbus context: " + modbus_strerror(errno));
    modbus_set_slave(ctx, opt.slave_id);
    const auto us = std::chrono::duration_cast<std::chrono::microseconds>(opt.response_timeout);
    modbus_set_response_timeout(ctx, static_cast<uint32_t>(us.count() / 1000000),
                                static_cast<uint32_t>(us.count() % 1000000));
    modbus_set_error_recovery(ctx, MODBUS_ERROR_RECOVERY_NONE);
    if (modbus_connect(ctx) < 0) {
      const std::string e = modbus_strerror(errno);
      close_ctx();
      throw LinkError(what + ": cannot connect: " + e);
    }
    try {
      uint16_t id[8];
      read(mb::kRegVendor, 8, id, "read identification");
      if (id[mb::kRegProtoMajor] != mb::kProtoMajor)
        throw DriverError(what + ": table speaks register-map protocol " +
                          std::to_string(id[mb::kRegProtoMajor]) + "." +
                          std::to_string(id[mb::kRegProtoMinor]) + ", rigd needs " +
                          std::to_string(mb::kProtoMajor) + ".x");
      if (id[mb::kRegAxisCount] != kNumAxes)
        throw DriverError(what + ": table has " + std::to_string(id[mb::kRegAxisCount]) +
                          " axes, rigd needs 3");
      const uint32_t probe = get_u32(id + mb::kRegWordOrderProbe, opt.word_order);
      if (probe != mb::kWordOrderProbe)
        throw DriverError(what + ": word order mismatch: configured " +
                          std::string(proto::word_order_name(opt.word_order)) +
                          " but the table's probe reads 0x" + hex(probe) +
                          " (set the other word order)");
      char buf[64];
      std::snprintf(buf, sizeof buf, "vendor 0x%04X model %u protocol %u.%u", id[0], id[1], id[2],
                    id[3]);
      write1(mb::kRegWatchdogTimeoutMs, static_cast<uint16_t>(opt.watchdog_timeout.count()),
             "set watchdog timeout");
      std::lock_guard lk(m);
      ident = buf;
    } catch (...) {
      close_ctx();
      throw;
    }
  }
  static std::string hex(uint32_t v) {
    char b[16];
    std::snprintf(b, sizeof b, "%08X", v);
    return b;
  }

  void mark_link_error(const std::string& e) {
    close_ctx();
    std::lock_guard lk(m);
    st.connected = false;
    st.last_error = e;
    ++st.errors;
  }

  // ---- polling ----------------------------------------------------------------
  void poll() {
    uint16_t g[mb::kGlobalEnd - mb::kRegEstop];
    read(mb::kRegEstop, static_cast<int>(std::size(g)), g, "read global status");
    std::array<uint16_t, mb::kAxReadEnd - mb::kAxActualPos> ax[kNumAxes];
    for (int i = 0; i < kNumAxes; ++i) {
      // A stop waits behind at most one request: drop this poll's snapshot.
      if (urgent.load(std::memory_order_acquire)) return;
      read(static_cast<uint16_t>(mb::axis_base(i) + mb::kAxActualPos),
           static_cast<int>(ax[i].size()), ax[i].data(),
           "read " + std::string(axis_name(static_cast<Axis>(i))) + " axis");
    }
    // The watchdog wants a write at least every timeout: refresh at a tenth
    // of it, not at every poll (back-to-back polls would double the traffic).
    const auto now = std::chrono::steady_clock::now();
    if (opt.watchdog_timeout.count() > 0 && now - refreshed_at >= opt.watchdog_timeout / 10) {
      write1(mb::kRegWatchdogRefresh, ++refresh_counter, "refresh watchdog");
      refreshed_at = now;
    }
    TurntableState s;
    {
      std::lock_guard lk(m);
      s = st;
    }
    const auto o = opt.word_order;
    auto G = [&](uint16_t reg) { return g[reg - mb::kRegEstop]; };
    s.connected = true;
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
      a.fault_code = *R(mb::kAxFaultCode);
      const uint16_t mode = *R(mb::kAxActualMode);
      a.mode = mode == mb::kModePosition ? AxisMode::position
               : mode == mb::kModeRate   ? AxisMode::rate
                                         : AxisMode::off;
    }
    s.polled_at = std::chrono::steady_clock::now();
    ++s.polls;
    std::function<void(const TurntableState&)> cb;
    {
      std::lock_guard lk(m);
      st = s;
      cb = state_cb;
    }
    if (cb) cb(s);
  }

  // ---- worker -----------------------------------------------------------------
  void run() {
    using clock = std::chrono::steady_clock;
    auto next_poll = clock::now();
    auto backoff = opt.backoff_initial;
    std::unique_lock lk(m);
    while (!stopping) {
      if (!ctx) {
        // Fail queued commands; reconnect with exponential back-off.
        auto pending = std::move(queue);
        queue.clear();
        const std::string why = st.last_error;
        lk.unlock();
        for (auto& c : pending)
          if (c.done) c.done(what + ": " + c.what + ": not connected (" + why + ")");
        try {
          open_ctx();
          lk.lock();
          st.connected = true;
          ++st.reconnects;
          backoff = opt.backoff_initial;
          next_poll = clock::now();
          continue;
        } catch (const std::exception& e) {
          lk.lock();
          st.last_error = e.what();
          ++st.errors;
          cv.wait_for(lk, backoff, [&] { return stopping; });
          backoff = std::min(backoff * 2, opt.backoff_max);
          continue;
        }
      }
      if (!queue.empty()) {
        Cmd c = std::move(queue.front());
        urgent.store(false, std::memory_order_release);
        queue.pop_front();
        lk.unlock();
        std::string err;
        try {
          c.op();
        } catch (const LinkError& e) {
          err = e.what();
          mark_link_error(err);
        } catch (const std::exception& e) {
          err = e.what();
          std::lock_guard lk2(m);
          st.last_error = err;
        }
        if (c.done) c.done(err);
        lk.lock();
        continue;
      }
      if (clock::now() >= next_poll) {
        lk.unlock();
        try {
          poll();
        } catch (const LinkError& e) {
          mark_link_error(e.what());
        } catch (const std::exception& e) {
          std::lock_guard lk2(m);
          st.last_error = e.what();
          ++st.errors;
        }
        lk.lock();
        const std::chrono::microseconds period{poll_us.load(std::memory_order_relaxed)};
        next_poll += period;
        if (next_poll < clock::now()) next_poll = clock::now() + period;
        continue;
      }
      cv.wait_until(lk, next_poll, [&] { return stopping || !queue.empty() || poll_changed; });
      poll_changed = false;
    }
  }

  void submit(std::string step, std::function<void()> op, Completion done, bool priority = false) {
    std::unique_lock lk(m);
    if (!started) {
      lk.unlock();
      if (done) done(what + ": " + step + ": not connected (call connect() first)");
      return;
    }
    Cmd c{std::move(step), std::move(op), std::move(done)};
    if (priority) {
      queue.push_front(std::move(c));
      urgent.store(true, std::memory_order_release);
    } else {
      queue.push_back(std::move(c));
    }
    lk.unlock();
    cv.notify_all();
  }
};

ModbusTurntable::ModbusTurntable(TurntableSpec spec, ModbusOptions opt)
    : impl_(std::make_unique<Impl>(std::move(spec), opt)) {}
ModbusTurntable::~ModbusTurntable() = default;

void ModbusTurntable::connect() {
  auto& I = *impl_;
  {
    std::lock_guard lk(I.m);
    if (I.started) return;
  }
  std::string last;
  auto backoff = I.opt.backoff_initial;
  for (int i = 0; i < std::max(1, I.opt.connect_attempts); ++i) {
    if (i > 0) {
      std::this_thread::sleep_for(backoff);
      backoff = std::min(backoff * 2, I.opt.backoff_max);
    }
    try {
      I.open_ctx();
      {
        std::lock_guard lk(I.m);
        I.st.connected = true;
        I.st.last_error.clear();
        I.started = true;
      }
      I.poll();
      I.worker = std::thread([&I] { I.run(); });
      return;
    } catch (const LinkError& e) {
      last = e.what();
      I.close_ctx();
    } catch (const DriverError&) {
      I.close_ctx();
      std::lock_guard lk(I.m);
      I.started = false;
      throw;  // a wrong table or configuration: retrying will not help
    }
  }
  std::lock_guard lk(I.m);
  I.started = false;
  throw DriverError(last + " (gave up after " +
                    std::to_string(std::max(1, I.opt.connect_attempts)) + " attempts)");
}

std::string ModbusTurntable::identification() const {
  std::lock_guard lk(impl_->m);
  return impl_->ident;
}
std::string ModbusTurntable::describe() const {
  return impl_->what;
}

namespace {
std::string step_name(const char* verb, Axis a) {
  return std::string(verb) + " " + std::string(axis_name(a));
}
}  // namespace

void ModbusTurntable::command_position(Axis a, double angle_rad, double speed_rad_s,
                                       Completion done) {
  auto* I = impl_.get();
  const uint16_t base = mb::axis_base(static_cast<int>(a));
  const std::string step = step_name("move", a);
  I->submit(
      step,
      [=] {
        uint16_t r[6];
        put_i64(r, mb::angle_counts_from_rad(angle_rad), I->opt.word_order);
        put_f32(r + 4, static_cast<float>(std::fabs(speed_rad_s) / kDeg), I->opt.word_order);
        I->write(static_cast<uint16_t>(base + mb::kAxTargetPos), 6, r, step + ": write targets");
        I->write1(static_cast<uint16_t>(base + mb::kAxMode), mb::kModePosition,
                  step + ": set mode");
      },
      std::move(done));
}

void ModbusTurntable::command_rate(Axis a, double rate_rad_s, Completion done) {
  auto* I = impl_.get();
  const uint16_t base = mb::axis_base(static_cast<int>(a));
  const std::string step = step_name("rate", a);
  I->submit(
      step,
      [=] {
        uint16_t r[2];
        put_f32(r, static_cast<float>(rate_rad_s / kDeg), I->opt.word_order);
        I->write(static_cast<uint16_t>(base + mb::kAxTargetRate), 2, r,
                 step + ": write target rate");
        I->write1(static_cast<uint16_t>(base + mb::kAxMode), mb::kModeRate, step + ": set mode");
      },
      std::move(done));
}

void ModbusTurntable::command_off(Axis a, Completion done) {
  auto* I = impl_.get();
  const uint16_t base = mb::axis_base(static_cast<int>(a));
  const std::string step = step_name("off", a);
  I->submit(
      step, [=] { I->write1(static_cast<uint16_t>(base + mb::kAxMode), mb::kModeOff, step); },
      std::move(done));
}

void ModbusTurntable::set_limits(Axis a, double max_rate_rad_s, double max_accel_rad_s2,
                                 Completion done) {
  auto* I = impl_.get();
  const uint16_t base = mb::axis_base(static_cast<int>(a));
  const std::string step = step_name("set limits", a);
  I->submit(
      step,
      [=] {
        uint16_t r[4];
        put_f32(r, static_cast<float>(max_rate_rad_s / kDeg), I->opt.word_order);
        put_f32(r + 2, static_cast<float>(max_accel_rad_s2 / kDeg), I->opt.word_order);
        I->write(static_cast<uint16_t>(base + mb::kAxMaxRate), 4, r, step);
      },
      std::move(done));
}

void ModbusTurntable::stop_all(Completion done) {
  auto* I = impl_.get();
  I->submit(
      "stop all", [=] { I->write1(mb::kRegGlobalCommand, mb::kCmdStopAll, "stop all"); },
      std::move(done), true);
}

void ModbusTurntable::clear_faults(Completion done) {
  auto* I = impl_.get();
  I->submit(
      "clear faults",
      [=] { I->write1(mb::kRegGlobalCommand, mb::kCmdClearFaults, "clear faults"); },
      std::move(done));
}

TurntableState ModbusTurntable::state() const {
  std::lock_guard lk(impl_->m);
  return impl_->st;
}

void ModbusTurntable::on_state(std::function<void(const TurntableState&)> cb) {
  std::lock_guard lk(impl_->m);
  impl_->state_cb = std::move(cb);
}

void ModbusTurntable::set_poll_period(std::chrono::microseconds period) {
  auto& I = *impl_;
  I.poll_us = std::max<int64_t>(0, period.count());
  {
    std::lock_guard lk(I.m);
    I.poll_changed = true;
  }
  I.cv.notify_all();
}

std::unique_ptr<Turntable> open_turntable(std::string_view spec) {
  if (is_canopen_spec(spec)) return open_canopen_turntable(spec);
  return std::make_unique<ModbusTurntable>(parse_turntable_spec(spec));
}

}  // namespace rig::drivers
