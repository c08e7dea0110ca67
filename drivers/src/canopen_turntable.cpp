// CanopenTurntable: start-up (NMT, SDO configuration of PDOs and heartbeats),
// the CiA 402 state machine per axis, profile position / velocity commands,
// and the state snapshot built at every SYNC. See proto/canopen-turntable.md.
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <mutex>
#include <thread>

#include "canopen_master.h"
#include "rig/calib/units.h"
#include "rig/drivers/canopen_turntable.h"
#include "rig/drivers/error.h"
#include "rig/proto/modbus_map.h"

namespace rig::drivers {

using namespace canopen;
namespace od = co::od;
using co::DriveState;

namespace {
struct Cmd {
  std::string what;
  std::function<void()> op;
  Completion done;
};
constexpr uint16_t kCwEnabled = co::kCwEnableOperation;
}  // namespace

struct CanopenTurntable::Impl {
  CanopenSpec spec;
  CanopenOptions opt;
  std::string what;

  mutable std::mutex m;
  std::condition_variable cv;
  std::deque<Cmd> queue;
  bool stopping = false, started = false;
  TurntableState st;
  std::string ident;
  std::function<void(const TurntableState&)> state_cb;
  Counters counters;
  std::thread worker;

  // ---- worker thread (or connect() before the worker starts) ----------------
  std::unique_ptr<CanTransport> bus;
  std::unique_ptr<Master> master;
  double cpr = 0;  ///< counts per revolution in use
  struct Axis402 {
    int64_t position_counts = 0;  ///< unwrapped 0x6064 (counts)
    int32_t last_raw = 0;
    bool have_position = false;
    int32_t target_raw = 0;  ///< last target position sent (counts, drive's int32)
    uint16_t cw = 0;         ///< last controlword sent
    bool rate_mode = false;  ///< last RPDO was RPDO2
    int32_t target_vel = 0;
    std::string fault_detail;  ///< EMCY or heartbeat loss text ("" none)
    bool rebooted = false;     ///< boot-up seen after start-up (latched)
  };
  std::array<Axis402, kNumAxes> ax;
  Clock::time_point t0 = Clock::now();

  Impl(CanopenSpec s, CanopenOptions o) : spec(std::move(s)), opt(std::move(o)) {
    what = to_string(spec);
    if (spec.heartbeat_timeout_ms)
      opt.heartbeat_timeout = std::chrono::milliseconds(spec.heartbeat_timeout_ms);
    if (!opt.log)
      opt.log = [](const std::string& m) { std::fprintf(stderr, "canopen: %s\n", m.c_str()); };
  }
  ~Impl() {
    {
      std::lock_guard lk(m);
      stopping = true;
    }
    cv.notify_all();
    if (worker.joinable()) worker.join();
    // Leave the drives safe: quick stop, then stop their NMT (no PDOs).
    if (master) {
      try {
        for (int i = 0; i < kNumAxes; ++i) send_cw(i, co::kCwQuickStop);
        master->nmt(co::NmtCommand::stop, 0);
      } catch (const std::exception&) {
      }
    }
  }

  // ---- helpers -----------------------------------------------------------------
  std::string axis_what(int i) const { return what + ": " + master->node_name(i); }
  DriveState drive(int i) const { return co::drive_state(master->node(i).statusword); }
  void send_cw(int i, uint16_t cw) {
    ax[i].cw = cw;
    if (ax[i].rate_mode)
      master->send_rpdo2(i, cw, ax[i].target_vel);
    else
      master->send_rpdo1(i, cw, ax[i].target_raw);
  }
  int32_t counts_per_s(double rad_s) const {
    const double c = std::round(rad_s / (2 * kPi) * cpr);
    return static_cast<int32_t>(std::clamp(c, -2147483647.0, 2147483647.0));
  }
  /// Waits (servicing the bus) until the drive's state is `want`.
  void wait_state(int i, DriveState want, const char* step) {
    const auto deadline = Clock::now() + opt.state_timeout;
    if (!master->pump_until(deadline, [&] { return drive(i) == want || master->node(i).lost; }) ||
        master->node(i).lost)
      throw DriverError(axis_what(i) + ": " + step + ": drive stayed in \"" +
                        co::drive_state_name(drive(i)) + "\", expected \"" +
                        co::drive_state_name(want) + "\"" +
                        (master->node(i).lost ? " (heartbeat lost)" : ""));
  }
  /// Fresh TPDO1 after a controlword: the next two SYNC cycles.
  void wait_fresh(int i) {
    const uint64_t n0 = master->node(i).tpdo1_count;
    master->pump_until(Clock::now() + opt.state_timeout,
                       [&] { return master->node(i).tpdo1_count >= n0 + 2; });
  }

  /// Drives node i to operation enabled (CiA 402 transitions 15, 2, 3, 4).
  void enable(int i) {
    if (master->node(i).lost)
      throw DriverError(axis_what(i) + ": heartbeat lost; clear faults once it is back");
    DriveState s = drive(i);
    if (s == DriveState::operation_enabled) return;
    if (s == DriveState::fault || s == DriveState::fault_reaction_active)
      throw DriverError(axis_what(i) + ": drive in fault" +
                        (ax[i].fault_detail.empty() ? "" : " (" + ax[i].fault_detail + ")") +
                        "; clear faults first");
    if (s == DriveState::quick_stop_active) {
      send_cw(i, co::kCwDisableVoltage);
      wait_state(i, DriveState::switch_on_disabled, "disable voltage");
      s = drive(i);
    }
    if (s == DriveState::switch_on_disabled || s == DriveState::not_ready_to_switch_on) {
      send_cw(i, co::kCwShutdown);
      wait_state(i, DriveState::ready_to_switch_on, "shutdown");
    }
    if (drive(i) == DriveState::ready_to_switch_on) {
      send_cw(i, co::kCwSwitchOn);
      wait_state(i, DriveState::switched_on, "switch on");
    }
    send_cw(i, co::kCwEnableOperation);
    wait_state(i, DriveState::operation_enabled, "enable operation");
  }

  void set_mode(int i, co::OpMode mode) {
    if (master->node(i).mode_display == static_cast<int8_t>(mode)) return;
    master->sdo_download(i, od::kModesOfOperation, 0,
                         static_cast<uint8_t>(static_cast<int8_t>(mode)), 1);
    if (!master->pump_until(Clock::now() + opt.state_timeout, [&] {
          return master->node(i).mode_display == static_cast<int8_t>(mode);
        }))
      throw DriverError(axis_what(i) + ": modes of operation display did not follow " +
                        std::to_string(static_cast<int>(mode)));
  }

  // ---- start-up ------------------------------------------------------------------
  void configure_pdo(int i, uint16_t comm, uint16_t map, uint32_t cob,
                     std::initializer_list<uint32_t> entries, uint8_t transmission) {
    master->sdo_download(i, comm, 1, cob | 0x80000000u, 4);  // disable while mapping
    master->sdo_download(i, map, 0, 0, 1);
    uint8_t k = 0;
    for (uint32_t e : entries) master->sdo_download(i, map, ++k, e, 4);
    master->sdo_download(i, map, 0, k, 1);
    master->sdo_download(i, comm, 2, transmission, 1);
    master->sdo_download(i, comm, 1, cob, 4);
  }

  void startup() {
    bus = open_can(spec.can);
    MasterEvents ev;
    ev.emcy = [this](int i, const co::Emcy& e) { on_emcy(i, e); };
    ev.heartbeat_lost = [this](int i) { on_heartbeat_lost(i); };
    ev.boot_up = [this](int i) {
      bool running = false;
      {
        std::lock_guard lk(m);
        running = started;
      }
      if (!running) return;
      // Its PDO mapping and heartbeat settings are gone: the axis is not ours.
      ax[i].rebooted = true;
      ax[i].fault_detail = "drive restarted (boot-up seen): " + master->node_name(i) +
                           " lost its configuration; restart rigd to configure it again";
      opt.log(ax[i].fault_detail);
    };
    ev.cycle = [this](bool complete) { publish(complete); };
    MasterTiming t{opt.sync_period, opt.heartbeat_period, opt.heartbeat_timeout, opt.sdo_timeout,
                   opt.master_node};
    master = std::make_unique<Master>(*bus, spec.node, t, what, std::move(ev));
    for (auto& a : ax) a = Axis402{};

    // NMT reset communication; each drive announces itself with a boot-up.
    for (int i = 0; i < kNumAxes; ++i)
      master->nmt(co::NmtCommand::reset_communication, spec.node[i]);
    master->pump_until(Clock::now() + opt.state_timeout, [&] {
      for (int i = 0; i < kNumAxes; ++i)
        if (master->node(i).boot_ups == 0) return false;
      return true;
    });
    master->set_periodic(false, true);  // the drives' consumers need our heartbeat

    std::string id_text;
    uint32_t cpr_read = 0;
    for (int i = 0; i < kNumAxes; ++i) {
      const uint32_t type = master->sdo_upload(i, od::kDeviceType, 0);
      if ((type & 0xFFFF) != 402)
        throw DriverError(axis_what(i) + ": device type 0x" + hex8(type) +
                          " is not a CiA 402 drive (profile 402 in the low 16 bits)");
      const uint32_t vendor = master->sdo_upload(i, od::kIdentity, 1);
      const uint32_t product = master->sdo_upload(i, od::kIdentity, 2);
      const uint32_t inc = master->sdo_upload(i, od::kEncoderResolution, 1);
      const uint32_t revs = master->sdo_upload(i, od::kEncoderResolution, 2);
      const uint32_t c = revs ? inc / revs : 0;
      if (spec.counts_per_rev == 0 && c == 0)
        throw DriverError(axis_what(i) + ": 0x608F position encoder resolution reads " +
                          std::to_string(inc) + "/" + std::to_string(revs) +
                          "; give cpr= in the turntable string");
      if (i == 0) cpr_read = c;
      if (spec.counts_per_rev == 0 && c != cpr_read)
        throw DriverError(axis_what(i) + ": " + std::to_string(c) +
                          " counts per revolution, the outer axis has " + std::to_string(cpr_read) +
                          "; give cpr= in the turntable string");
      id_text += (i ? ", " : "") + std::string(axis_name(static_cast<Axis>(i))) + " node " +
                 std::to_string(spec.node[i]) + " vendor 0x" + hex8(vendor) + " product 0x" +
                 hex8(product);

      const uint8_t n = spec.node[i];
      using co::map_entry;
      configure_pdo(i, od::kRpdoComm, od::kRpdoMap, co::kCobRpdo1 + n,
                    {map_entry(od::kControlword, 0, 16), map_entry(od::kTargetPosition, 0, 32)},
                    0xFF);
      configure_pdo(i, od::kRpdoComm + 1, od::kRpdoMap + 1, co::kCobRpdo2 + n,
                    {map_entry(od::kControlword, 0, 16), map_entry(od::kTargetVelocity, 0, 32)},
                    0xFF);
      configure_pdo(i, od::kTpdoComm, od::kTpdoMap, co::kCobTpdo1 + n,
                    {map_entry(od::kStatusword, 0, 16), map_entry(od::kPositionActual, 0, 32),
                     map_entry(od::kModesDisplay, 0, 8)},
                    1);
      configure_pdo(i, od::kTpdoComm + 1, od::kTpdoMap + 1, co::kCobTpdo2 + n,
                    {map_entry(od::kVelocityActual, 0, 32), map_entry(od::kErrorCode, 0, 16)}, 1);
      master->sdo_download(i, od::kQuickStopOption, 0, 2, 2);  // ramp, then switch on disabled
      master->sdo_download(i, od::kProducerHeartbeat, 0,
                           static_cast<uint32_t>(opt.heartbeat_period.count()), 2);
      master->sdo_download(
          i, od::kConsumerHeartbeat, 1,
          (uint32_t{opt.master_node} << 16) | static_cast<uint32_t>(opt.heartbeat_timeout.count()),
          4);
      // The position the drive holds is its first target: no jump on enable.
      ax[i].target_raw = static_cast<int32_t>(master->sdo_upload(i, od::kPositionActual, 0));
    }
    cpr = spec.counts_per_rev ? spec.counts_per_rev : cpr_read;
    for (int i = 0; i < kNumAxes; ++i) master->nmt(co::NmtCommand::start, spec.node[i]);
    master->set_periodic(true, true);
    for (int i = 0; i < kNumAxes; ++i) master->monitor(i, true);
    // First complete cycle: every drive operational and sending its TPDOs.
    const uint64_t polls0 = st.polls;
    if (!master->pump_until(Clock::now() + opt.state_timeout, [&] {
          std::lock_guard lk(m);
          return st.polls > polls0;
        })) {
      std::string missing;
      for (int i = 0; i < kNumAxes; ++i)
        if (master->node(i).tpdo1_count == 0) {
          missing += ' ';
          missing += master->node_name(i);
        }
      throw DriverError(what + ": no TPDOs after NMT start from" +
                        (missing.empty() ? std::string(" some drive") : missing));
    }
    char b[96];
    std::snprintf(b, sizeof b, "; %.0f counts/rev, SYNC %lld ms, heartbeat %lld ms", cpr,
                  static_cast<long long>(opt.sync_period.count()),
                  static_cast<long long>(opt.heartbeat_period.count()));
    std::lock_guard lk(m);
    ident = "CiA 402 drives: " + id_text + b;
  }
  static std::string hex8(uint32_t v) {
    char b[16];
    std::snprintf(b, sizeof b, "%08X", v);
    return b;
  }

  // ---- events ------------------------------------------------------------------------
  void on_emcy(int i, const co::Emcy& e) {
    char reg[8];
    std::snprintf(reg, sizeof reg, "0x%02X", e.error_register);
    const std::string text = "EMCY " + co::emcy_text(e.error_code);
    opt.log(master->node_name(i) + ": " + text + ", error register " + reg);
    if (e.error_code != co::kEmcyNone)
      ax[i].fault_detail = text;
    else if (!master->node(i).lost)
      ax[i].fault_detail.clear();
    std::lock_guard lk(m);
    st.last_error = what + ": " + master->node_name(i) + ": " + text;
  }

  void on_heartbeat_lost(int i) {
    const std::string text = "heartbeat lost: " + master->node_name(i) + " silent for more than " +
                             std::to_string(opt.heartbeat_timeout.count()) + " ms";
    opt.log(text + "; quick stop on the other axes");
    ax[i].fault_detail = text;
    // A lost axis cannot be trusted to hold the plan: stop the others.
    for (int k = 0; k < kNumAxes; ++k)
      if (k != i && !master->node(k).lost) send_cw(k, co::kCwQuickStop);
    std::lock_guard lk(m);
    st.last_error = what + ": " + text;
  }

  /// The state snapshot of the cycle that just ended (called before each SYNC).
  void publish(bool complete) {
    TurntableState s;
    {
      std::lock_guard lk(m);
      s = st;
    }
    s.connected = true;
    s.estop = false;  // a CiA 402 drive has no table-wide e-stop input: GPIO reports it
    s.interlock_closed = true;
    s.watchdog_lapsed = false;
    s.table_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
    for (int i = 0; i < kNumAxes; ++i) {
      const NodeImage& n = master->node(i);
      Axis402& x = ax[i];
      if (!x.have_position) {
        x.position_counts = n.position_counts;
        x.have_position = true;
      } else {
        // Continuous angle from the wrapping 32-bit counter.
        x.position_counts += static_cast<int32_t>(static_cast<uint32_t>(n.position_counts) -
                                                  static_cast<uint32_t>(x.last_raw));
      }
      x.last_raw = n.position_counts;
      AxisState& a = s.axis[i];
      const DriveState d = co::drive_state(n.statusword);
      const bool enabled = d == DriveState::operation_enabled;
      a.mode =
          !enabled                                                              ? AxisMode::off
          : n.mode_display == static_cast<int8_t>(co::OpMode::profile_position) ? AxisMode::position
          : n.mode_display == static_cast<int8_t>(co::OpMode::profile_velocity) ? AxisMode::rate
                                                                                : AxisMode::off;
      a.angle_rad = static_cast<double>(x.position_counts) / cpr * 2 * kPi;
      a.rate_rad_s = n.velocity_counts_s / cpr * 2 * kPi;
      const bool reached = n.statusword & co::kSwTargetReached;
      a.in_position = a.mode == AxisMode::position && reached;
      a.at_rate = a.mode == AxisMode::rate && reached;
      a.moving = n.velocity_counts_s != 0;
      a.homed = true;
      a.limit = n.error_code == co::kEmcySoftwareLimit;
      a.fault =
          n.lost || x.rebooted || d == DriveState::fault || d == DriveState::fault_reaction_active;
      if (n.lost)
        a.fault_code = co::kEmcyHeartbeat;
      else if (x.rebooted)
        a.fault_code = co::kEmcyGeneric;
      else if (a.fault)
        a.fault_code = n.error_code ? n.error_code : co::kEmcyGeneric;
      else
        a.fault_code = 0;
      if (a.fault && x.fault_detail.empty())
        x.fault_detail = "drive fault " + co::emcy_text(a.fault_code);
      if (!a.fault)
        a.fault_detail.clear();
      else if (a.fault_detail != x.fault_detail)
        a.fault_detail = x.fault_detail;  // allocates only when the fault changes
    }
    s.polled_at = Clock::now();
    if (complete) ++s.polls;
    std::function<void(const TurntableState&)> cb;
    {
      std::lock_guard lk(m);
      st = s;
      cb = state_cb;
      counters = {master->syncs(), master->tpdos(), master->emcys(), master->heartbeats(),
                  master->sdo_transfers()};
    }
    if (cb && complete) cb(s);
  }

  // ---- commands (worker thread) ---------------------------------------------------------
  void do_position(int i, double angle_rad, double speed_rad_s) {
    const double want_counts = std::round(angle_rad / (2 * kPi) * cpr);
    const int64_t delta = static_cast<int64_t>(want_counts) - ax[i].position_counts;
    if (std::llabs(delta) > 0x7FFFFFFFLL)
      throw DriverError(axis_what(i) + ": move of " + std::to_string(delta) +
                        " counts exceeds the 32-bit target range");
    const uint32_t v =
        static_cast<uint32_t>(std::max<int32_t>(1, counts_per_s(std::fabs(speed_rad_s))));
    master->sdo_download(i, od::kProfileVelocity, 0, v, 4);
    set_mode(i, co::OpMode::profile_position);
    enable(i);
    ax[i].rate_mode = false;
    ax[i].target_raw =
        static_cast<int32_t>(static_cast<uint32_t>(ax[i].last_raw) + static_cast<uint32_t>(delta));
    // New set-point (bit 4) applied at once (bit 5); the drive acknowledges
    // with statusword bit 12, then we drop bit 4 (CiA 402 handshake).
    send_cw(i, kCwEnabled | co::kCwNewSetPoint | co::kCwChangeImmediately);
    const bool acked = master->pump_until(Clock::now() + opt.state_timeout, [&] {
      return (master->node(i).statusword & co::kSwSetPointAck) || master->node(i).lost ||
             drive(i) != DriveState::operation_enabled;
    });
    send_cw(i, kCwEnabled);
    if (!acked || !(master->node(i).statusword & co::kSwSetPointAck))
      throw DriverError(axis_what(i) + ": set-point not acknowledged (drive \"" +
                        co::drive_state_name(drive(i)) + "\")" +
                        (ax[i].fault_detail.empty() ? "" : ": " + ax[i].fault_detail));
    master->pump_until(Clock::now() + opt.state_timeout,
                       [&] { return !(master->node(i).statusword & co::kSwSetPointAck); });
  }

  void do_rate(int i, double rate_rad_s) {
    set_mode(i, co::OpMode::profile_velocity);
    ax[i].rate_mode = true;
    ax[i].target_vel = counts_per_s(rate_rad_s);
    enable(i);
    send_cw(i, kCwEnabled);  // RPDO2 carries the target velocity
    wait_fresh(i);
  }

  void do_off(int i) {
    if (master->node(i).lost) return;
    const DriveState d = drive(i);
    if (d != DriveState::operation_enabled) return;
    send_cw(i, co::kCwDisableOperation);  // the drive ramps to rest, then switched on
    wait_state(i, DriveState::switched_on, "disable operation");
  }

  void do_limits(int i, double max_rate_rad_s, double max_accel_rad_s2) {
    const auto v = static_cast<uint32_t>(std::max<int32_t>(1, counts_per_s(max_rate_rad_s)));
    const auto acc = static_cast<uint32_t>(std::max<int32_t>(1, counts_per_s(max_accel_rad_s2)));
    master->sdo_download(i, od::kMaxProfileVelocity, 0, v, 4);
    master->sdo_download(i, od::kProfileAcceleration, 0, acc, 4);
    master->sdo_download(i, od::kProfileDeceleration, 0, acc, 4);
  }

  void do_stop_all() {
    for (int i = 0; i < kNumAxes; ++i)
      if (!master->node(i).lost && drive(i) == DriveState::operation_enabled)
        send_cw(i, co::kCwQuickStop);
    master->pump_until(Clock::now() + opt.state_timeout, [&] {
      for (int i = 0; i < kNumAxes; ++i)
        if (!master->node(i).lost && (drive(i) == DriveState::operation_enabled ||
                                      drive(i) == DriveState::quick_stop_active))
          return false;
      return true;
    });
  }

  void do_clear_faults() {
    for (int i = 0; i < kNumAxes; ++i) {
      NodeImage& n = master->node(i);
      if (ax[i].rebooted)
        throw DriverError(axis_what(i) +
                          ": the drive restarted and lost its configuration; "
                          "reconnect (restart rigd) to configure it again");
      if (n.lost) {
        if (Clock::now() - n.last_heartbeat > opt.heartbeat_timeout)
          throw DriverError(axis_what(i) + ": still no heartbeat; cannot clear");
        master->clear_lost(i);
      }
      const DriveState d = drive(i);
      if (d == DriveState::fault) {
        send_cw(i, 0);
        master->pump_for(opt.sync_period * 2);
        send_cw(i, co::kCwFaultReset);  // 0 -> 1 edge of bit 7
        wait_state(i, DriveState::switch_on_disabled, "fault reset");
        send_cw(i, 0);
      }
      ax[i].fault_detail.clear();
    }
  }

  // ---- worker loop -----------------------------------------------------------------
  void link_lost(const std::string& e) {
    master.reset();
    bus.reset();
    std::lock_guard lk(m);
    st.connected = false;
    st.last_error = e;
    ++st.errors;
  }

  void run() {
    auto backoff = opt.backoff_initial;
    std::unique_lock lk(m);
    while (!stopping) {
      if (!master) {
        auto pending = std::move(queue);
        queue.clear();
        const std::string why = st.last_error;
        lk.unlock();
        for (auto& c : pending)
          if (c.done) c.done(what + ": " + c.what + ": not connected (" + why + ")");
        try {
          startup();
          lk.lock();
          st.connected = true;
          ++st.reconnects;
          backoff = opt.backoff_initial;
        } catch (const std::exception& e) {
          master.reset();
          bus.reset();
          lk.lock();
          st.last_error = e.what();
          ++st.errors;
          cv.wait_for(lk, backoff, [&] { return stopping; });
          backoff = std::min(backoff * 2, opt.backoff_max);
        }
        continue;
      }
      if (!queue.empty()) {
        Cmd c = std::move(queue.front());
        queue.pop_front();
        lk.unlock();
        std::string err;
        try {
          c.op();
        } catch (const std::exception& e) {
          err = e.what();
          std::lock_guard lk2(m);
          st.last_error = err;
        }
        if (c.done) c.done(err);
        lk.lock();
        continue;
      }
      lk.unlock();
      try {
        // Service the bus for up to one SYNC period, back at once for a command.
        master->pump_until(Clock::now() + opt.sync_period, [&] {
          std::lock_guard lk2(m);
          return stopping || !queue.empty();
        });
      } catch (const DriverError& e) {
        link_lost(e.what());
      }
      lk.lock();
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
    if (priority)
      queue.push_front(std::move(c));
    else
      queue.push_back(std::move(c));
    lk.unlock();
    cv.notify_all();
  }
};

CanopenTurntable::CanopenTurntable(CanopenSpec spec, CanopenOptions opt)
    : impl_(std::make_unique<Impl>(std::move(spec), std::move(opt))) {}
CanopenTurntable::~CanopenTurntable() = default;

void CanopenTurntable::connect() {
  auto& I = *impl_;
  {
    std::lock_guard lk(I.m);
    if (I.started) return;
  }
  std::string last;
  auto backoff = I.opt.backoff_initial;
  const int attempts = std::max(1, I.opt.connect_attempts);
  for (int k = 0; k < attempts; ++k) {
    if (k > 0) {
      std::this_thread::sleep_for(backoff);
      backoff = std::min(backoff * 2, I.opt.backoff_max);
    }
    try {
      I.startup();
      {
        std::lock_guard lk(I.m);
        I.st.connected = true;
        I.st.last_error.clear();
        I.started = true;
      }
      I.worker = std::thread([&I] { I.run(); });
      return;
    } catch (const SdoError& e) {
      last = e.what();
      I.master.reset();
      I.bus.reset();
      if (!e.timed_out) throw DriverError(last);  // the drive refused: retrying will not help
    } catch (const DriverError& e) {
      last = e.what();
      I.master.reset();
      I.bus.reset();
    }
  }
  throw DriverError(last + " (gave up after " + std::to_string(attempts) + " attempts)");
}

std::string CanopenTurntable::identification() const {
  std::lock_guard lk(impl_->m);
  return impl_->ident;
}
std::string CanopenTurntable::describe() const {
  return impl_->what;
}

namespace {
std::string step_name(const char* verb, Axis a) {
  return std::string(verb) + " " + std::string(axis_name(a));
}
}  // namespace

void CanopenTurntable::command_position(Axis a, double angle_rad, double speed_rad_s,
                                        Completion done) {
  auto* I = impl_.get();
  const int i = static_cast<int>(a);
  I->submit(
      step_name("move", a), [=] { I->do_position(i, angle_rad, speed_rad_s); }, std::move(done));
}
void CanopenTurntable::command_rate(Axis a, double rate_rad_s, Completion done) {
  auto* I = impl_.get();
  const int i = static_cast<int>(a);
  I->submit(
      step_name("rate", a), [=] { I->do_rate(i, rate_rad_s); }, std::move(done));
}
void CanopenTurntable::command_off(Axis a, Completion done) {
  auto* I = impl_.get();
  const int i = static_cast<int>(a);
  I->submit(
      step_name("off", a), [=] { I->do_off(i); }, std::move(done));
}
void CanopenTurntable::set_limits(Axis a, double max_rate_rad_s, double max_accel_rad_s2,
                                  Completion done) {
  auto* I = impl_.get();
  const int i = static_cast<int>(a);
  I->submit(
      step_name("set limits", a), [=] { I->do_limits(i, max_rate_rad_s, max_accel_rad_s2); },
      std::move(done));
}
void CanopenTurntable::stop_all(Completion done) {
  auto* I = impl_.get();
  I->submit(
      "stop all", [=] { I->do_stop_all(); }, std::move(done), true);
}
void CanopenTurntable::clear_faults(Completion done) {
  auto* I = impl_.get();
  I->submit(
      "clear faults", [=] { I->do_clear_faults(); }, std::move(done));
}
TurntableState CanopenTurntable::state() const {
  std::lock_guard lk(impl_->m);
  return impl_->st;
}
void CanopenTurntable::on_state(std::function<void(const TurntableState&)> cb) {
  std::lock_guard lk(impl_->m);
  impl_->state_cb = std::move(cb);
}
CanopenTurntable::Counters CanopenTurntable::counters() const {
  std::lock_guard lk(impl_->m);
  Counters c = impl_->counters;
  return c;
}

std::unique_ptr<Turntable> open_canopen_turntable(std::string_view spec, CanopenOptions opt) {
  return std::make_unique<CanopenTurntable>(parse_canopen_spec(spec), std::move(opt));
}

}  // namespace rig::drivers
