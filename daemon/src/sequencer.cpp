#include "rig/daemon/sequencer.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <boost/asio/post.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <tuple>

#include "rig/daemon/run_records.h"
#include "rig/daemon/run_solve.h"
#include "rig/daemon/run_store.h"
#include "rig/daemon/version.h"
#include "rig/drivers/transport_spec.h"
#include "rig/proto/imu_can.h"
#include "rig/proto/run_format.h"

namespace rig::daemon {

namespace fs = std::filesystem;
using json = nlohmann::json;
using drivers::Axis;

std::string_view phase_name(Phase p) {
  switch (p) {
    case Phase::preflight:
      return "preflight";
    case Phase::move:
      return "move";
    case Phase::settle:
      return "settle";
    case Phase::static_window:
      return "static";
    case Phase::align:
      return "align";
    case Phase::rotate:
      return "rotate";
    case Phase::dwell:
      return "dwell";
    case Phase::solve:
      return "solve";
    case Phase::done:
      return "done";
  }
  return "?";
}

long resident_kb() {
  std::ifstream in("/proc/self/statm");
  long size = 0, rss = 0;
  in >> size >> rss;
  return rss * (::sysconf(_SC_PAGESIZE) / 1024);
}

namespace {
/// `c` with the plan-wide values the plan runs with (the plan's own win).
PlanConfig as_run(PlanConfig c, const PlanTiming& t) {
  c.align_s = t.align_s;
  c.dwell_s = t.dwell_s;
  c.rate_radps = t.rate_radps;
  c.accel_radps2 = t.accel_radps2;
  c.settle_s = t.settle_s;
  return c;
}
}  // namespace

Sequencer::Sequencer(boost::asio::io_context& io, RigHandles rig, const Config& cfg, Plan plan,
                     PlanConfig timing, std::string id, fs::path dir, std::function<void()> on_end)
    : io_(io),
      rig_(rig),
      cfg_(cfg),
      plan_(timed_plan(plan, timing.timing())),
      timing_(as_run(timing, plan_.timing)),
      id_(std::move(id)),
      dir_(std::move(dir)),
      on_end_(std::move(on_end)) {}

Sequencer::~Sequencer() {
  join();
}

void Sequencer::join() {
  if (solver_.joinable()) solver_.join();
}

double Sequencer::sensor_now() const {
  return rig_.stream.last_t();
}

void Sequencer::start(const json& options) {
  options_ = options;
  if (steps_total() == 0) throw InputError("plan \"" + plan_.name + "\" has no rotations");
  RunInfo info;
  info.site = cfg_.site();
  info.gravity_given = info.earth_rate_given = true;
  info.geometry = Geometry::horizontal;
  info.base_azimuth_rad = cfg_.base_azimuth_deg * kDeg;
  info.imu_rate_hz = cfg_.imu_rate_hz;
  if (!cfg_.imu_map.empty()) {
    // The run keeps the IMU map it was decoded with: a copy beside the data.
    info.imu_dbc_file = "imu.dbc";
    info.imu_map_file = "imu-map.toml";
    std::error_code ec;
    std::filesystem::create_directories(dir_, ec);
    for (const auto& [from, to] :
         {std::pair{cfg_.imu_dbc, info.imu_dbc_file}, std::pair{cfg_.imu_map, info.imu_map_file}})
      if (!std::filesystem::copy_file(from, dir_ / to,
                                      std::filesystem::copy_options::overwrite_existing, ec))
        throw InputError((dir_ / to).string() + ": cannot copy " + from.string() + " there (" +
                         ec.message() + "); check [rig] imu_dbc / imu_map and the storage dir");
  }
  if (cfg_.capture) {
    info.capture_file = "bus.log";
    info.capture_interface = std::visit(
        [](const auto& spec) -> std::string {
          using T = std::decay_t<decltype(spec)>;
          if constexpr (std::is_same_v<T, drivers::SocketCanSpec>)
            return spec.iface;
          else if constexpr (std::is_same_v<T, drivers::SocketcandSpec>)
            return spec.bus;
          else
            return spec.name;
        },
        drivers::parse_can_spec(cfg_.imu));
  }
  info.unit_serial = options.value("serial", "");
  info.unit_model = options.value("model", "");
  auto writer = std::make_unique<RunWriter>(dir_, info);
  writer->open_temperature();  // rows from the IMU's health frames (ImuStream)
  writer->open_imu_status();   // rows of the samples the IMU flagged (ImuStream)
  if (plan_.has_static_windows()) writer->open_static();  // rows as the windows end
  json meta = {{"format", "rigd-run/1"},
               {"id", id_},
               {"started", utc_now_iso()},
               {"rigd_version", kVersion},
               {"plan",
                {{"name", plan_.name},
                 {"align_s", timing_.align_s},
                 {"dwell_s", timing_.dwell_s},
                 {"rate_dps", timing_.rate_radps / kDeg},
                 {"accel_dps2", timing_.accel_radps2 / kDeg},
                 {"move_rate_dps", timing_.move_rate_radps / kDeg},
                 {"settle_s", timing_.settle_s}}},
               {"steps_total", steps_total()},
               {"rig", {{"turntable", cfg_.turntable}, {"imu", cfg_.imu}, {"gpio", cfg_.gpio}}},
               {"options", options}};
  write_json_atomic(dir_ / "rigd-run.json", meta);
  {
    // Kept for outcome.json: a full disk must not leave the run without one.
    std::ofstream r(reserve_path(), std::ios::binary);
    r << std::string(kReserveBytes, '\n');
    if (!r.flush())
      throw InputError(reserve_path().string() + ": cannot write (is the disk full?)");
  }
  rig_.stream.begin_recording(std::move(writer), &rig_.table);
  // Nothing moves the table before the first position: the preflight's
  // samples teach the IMU's rest level (closed in begin_position()).
  rig_.stream.set_rest_window(-INFINITY, INFINITY);

  const auto st = rig_.table.state();
  for (int a = 0; a < 3; ++a) target_[a] = st.axis[a].angle_rad;
  const double max_rate = std::max(timing_.rate_radps, timing_.move_rate_radps);
  auto self = shared_from_this();
  const uint64_t gen = cmd_gen_;
  clear_latched_faults(st);
  for (Axis a : drivers::kAxes) {
    ++pending_cmds_;
    rig_.table.set_limits(
        a, max_rate * 1.05, timing_.accel_radps2, [self, gen](const std::string& e) {
          boost::asio::post(self->io_, [self, gen, e] { self->command_done(gen, e); });
        });
  }
  phase_ = Phase::preflight;
  wall0_ = preflight_wall0_ = std::chrono::steady_clock::now();
  const auto h = rig_.stream.health();
  std::tie(preflight_samples0_, preflight_t0_) = rig_.stream.count_at();
  preflight_gaps0_ = h.gaps;
  faulted0_ = faulted_logged_ = h.faulted;
  unfit0_ = h.unfit;
  phase_start_t_ = sensor_now();
  spdlog::info("run {}: started ({} steps, plan {}, align {} s, dwell {} s) in {}", id_,
               steps_total(), plan_.name, timing_.align_s, timing_.dwell_s, dir_.string());
}

void Sequencer::clear_latched_faults(const drivers::TurntableState& st) {
  // Faults a previous master left latched (its silence lapsed the table's
  // watchdog; a drive that lost the link answers again), and the latched
  // trace of an e-stop released or an interlock closed since, are cleared
  // here; an asserted e-stop, an open interlock, a limit or a drive fault
  // never.
  std::vector<std::string> what;
  if (st.watchdog_lapsed) what.push_back("communication watchdog lapsed");
  bool other_fault = false;
  for (Axis a : drivers::kAxes) {
    const auto& s = st[a];
    if (!s.fault) continue;
    const bool released = (s.fault_cause == drivers::FaultCause::estop && !st.estop) ||
                          (s.fault_cause == drivers::FaultCause::interlock && st.interlock_closed);
    if (!released && !drivers::fault_clearable_by_preflight(s.fault_cause)) {
      other_fault = true;
    } else if (s.fault_cause != drivers::FaultCause::watchdog || !st.watchdog_lapsed) {
      what.push_back(std::string(drivers::axis_name(a)) + " axis: " + s.fault_text());
    }
  }
  if (what.empty() || other_fault || st.estop || !st.interlock_closed) return;
  std::string text;
  for (const auto& w : what) text += (text.empty() ? "" : "; ") + w;
  spdlog::warn("run {}: preflight: clearing latched faults left from before: {}", id_, text);
  cleared_faults_ = json::array();
  for (const auto& w : what) cleared_faults_.push_back(w);
  clearing_faults_ = true;
  ++pending_cmds_;
  auto self = shared_from_this();
  const uint64_t gen = cmd_gen_;
  rig_.table.clear_faults([self, gen](const std::string& e) {
    boost::asio::post(self->io_, [self, gen, e] {
      if (gen != self->cmd_gen_) return;
      self->cleared_at_polls_ = self->rig_.table.state().polls;
      self->clearing_faults_ = false;
      if (e.empty())
        spdlog::info("run {}: preflight: latched faults cleared", self->id_);
      else
        self->cleared_faults_ = nullptr;
      self->command_done(gen, e.empty() ? e : "clear faults: " + e);
    });
  });
}

bool Sequencer::clear_unconfirmed(const drivers::TurntableState& st) const {
  return !cleared_faults_.is_null() && (clearing_faults_ || st.polls < cleared_at_polls_ + 2);
}

void Sequencer::command_done(uint64_t gen, const std::string& err) {
  if (gen != cmd_gen_ || phase_ >= Phase::solve) return;
  --pending_cmds_;
  if (!err.empty()) {
    // A command the table refused because of an e-stop, an open interlock
    // or a link loss it has not been polled for yet: the next poll names
    // the cause (tick()); the command's error is the reason only if not.
    if (cmd_error_.empty()) {
      cmd_error_ = "turntable: " + err;
      cmd_error_polls_ = rig_.table.state().polls;
      cmd_error_at_ = std::chrono::steady_clock::now();
    }
    return;
  }
  if (pending_cmds_ == 0) polls_after_cmd_ = rig_.table.state().polls;
}

double Sequencer::rest_from_t() const {
  return std::max(settled_t_, rig_.stream.last_turning_t());
}

bool Sequencer::imu_at_rest_since(double t) {
  // The table said it is in position at settled_t_ (by its polls, wall
  // time); the IMU's samples may still show the turn's end after that when
  // the stream lags the polls. A settle of samples at rest after the last
  // one that turned, in sensor time, before a window starts.
  const double from = rest_from_t();
  if (t >= from + timing_.settle_s) return true;
  if (t > settled_t_ + timing_.settle_s + kImuTurningAfterSettledS) {
    std::ostringstream m;
    m.precision(3);
    m << "turntable: reports in position but the IMU still turns ("
      << rig_.stream.last_turning_rate_radps() / kDeg << " deg/s, " << t - settled_t_
      << " s after; check the axis' encoder and the IMU's mounting)";
    abort(m.str());
  }
  return false;
}

bool Sequencer::table_settled() const {
  const auto st = rig_.table.state();
  if (st.polls < polls_after_cmd_ + 2) return false;
  for (int a : moving_axes_) {
    const auto& s = st.axis[a];
    if (!s.in_position || s.moving) return false;
  }
  return true;
}

void Sequencer::check_safety(drivers::SafetyTrip trip, const std::string& trip_reason) {
  // The lines lost read as an e-stop (the stop is sent all the same): name the cause.
  if (trip == drivers::SafetyTrip::gpio_link_lost)
    return abort(trip_reason.empty() ? std::string("GPIO link lost") : trip_reason);
  if (trip == drivers::SafetyTrip::estop) return abort("estop");
  if (trip == drivers::SafetyTrip::interlock_open) return abort("interlock");
  const auto st = rig_.table.state();
  if (st.estop) return abort("estop");
  if (!st.interlock_closed) return abort("interlock");
  if (!st.connected) return abort("turntable: link lost (" + st.last_error + ")");
  // Latched faults being cleared by the preflight: until a poll after the clear.
  if (phase_ == Phase::preflight && clear_unconfirmed(st)) return;
  if (st.watchdog_lapsed) return abort("turntable: communication watchdog lapsed");
  for (Axis a : drivers::kAxes) {
    const auto& s = st[a];
    // An axis stopped by the e-stop or the interlock can be polled before
    // the table's global flag: report the cause, not the axis.
    if (s.fault && s.fault_cause == drivers::FaultCause::estop) return abort("estop");
    if (s.fault && s.fault_cause == drivers::FaultCause::interlock) return abort("interlock");
    if (s.fault || s.limit)
      return abort("turntable fault: " + std::string(drivers::axis_name(a)) +
                   " axis: " + (s.limit ? std::string("limit switch") : s.fault_text()));
  }
  const auto h = rig_.stream.health();
  if (!h.link_error.empty()) return abort("imu dropout: " + h.link_error);
  if (h.since_last_s > cfg_.imu_timeout_s) {
    std::ostringstream m;
    m.precision(3);
    m << "imu dropout: no sample for " << h.since_last_s << " s";
    return abort(m.str());
  }
  if (const auto e = rig_.stream.storage_error(); !e.empty()) return abort("storage: " + e);
  // Samples the IMU itself flags faulty or in warm-up are recorded (the
  // solve refuses a step that holds them): say so while it happens, not
  // only at the end. Saturation is judged by the solve alone: a fast move
  // between positions clips honestly and is in no step.
  if (h.faulted > faulted_logged_ &&
      std::chrono::steady_clock::now() - faulted_logged_at_ >= std::chrono::seconds(10)) {
    faulted_logged_ = h.faulted;
    faulted_logged_at_ = std::chrono::steady_clock::now();
    spdlog::warn(
        "run {}: the IMU flagged {} sample(s) of this run {} (imu_status.csv); a step that holds "
        "them will not calibrate",
        id_, h.faulted - faulted0_, proto::imu::status_text(h.faulted_bits));
  }
}

void Sequencer::tick(drivers::SafetyTrip trip, const std::string& trip_reason) {
  if (phase_ >= Phase::solve) return;
  check_safety(trip, trip_reason);
  if (phase_ >= Phase::solve) return;
  if (!cmd_error_.empty()) {
    const auto st = rig_.table.state();
    if (st.polls >= cmd_error_polls_ + 2 || !st.connected ||
        std::chrono::steady_clock::now() - cmd_error_at_ > std::chrono::seconds(1))
      abort(cmd_error_);
    return;
  }
  static int rss_div = 0;
  if (++rss_div % 20 == 0) peak_rss_kb_ = std::max(peak_rss_kb_, resident_kb());
  const double t = sensor_now();
  if (std::isnan(t)) return;
  if (!std::isnan(deadline_t_) && t > deadline_t_) {
    // The timeout (3 x the planned motion time + 60 s of sensor time,
    // proto/modbus-turntable.md "Timing"): name the axes still not there.
    std::string axes;
    const auto st = rig_.table.state();
    for (int a : moving_axes_)
      if (!st.axis[a].in_position || st.axis[a].moving)
        axes += (axes.empty() ? "" : ", ") + std::string(drivers::axis_name(Axis(a)));
    abort("turntable: " + std::string(phase_name(phase_)) + " did not reach in-position in time (" +
          (axes.empty() ? "?" : axes) + " axis never reported in_position)");
    return;
  }
  switch (phase_) {
    case Phase::preflight: {
      if (std::isnan(preflight_t0_)) {  // no sample yet at start()
        std::tie(preflight_samples0_, preflight_t0_) = rig_.stream.count_at();
        phase_start_t_ = preflight_t0_;
      }
      if (std::isnan(phase_start_t_)) phase_start_t_ = t;
      if (std::isnan(run_t0_)) run_t0_ = t;
      const double wall =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - preflight_wall0_)
              .count();
      // Not before the polls after a clear of latched faults show it took:
      // the state before it would abort the run the moment it moves.
      if (t - phase_start_t_ < cfg_.preflight_s || pending_cmds_ > 0 ||
          clear_unconfirmed(rig_.table.state())) {
        if (wall > 30.0 + cfg_.preflight_s) abort("preflight: IMU stream or turntable too slow");
        return;
      }
      const auto h = rig_.stream.health();
      // The count and the time as one pair: read apart, they disagree by
      // the samples that came in between (a burst on a slow host read 11 %
      // high at 50 Hz).
      const auto [n1, t1] = rig_.stream.count_at();
      if (!(t1 > preflight_t0_)) return;  // preflight_s = 0: a sample more
      const double rate = static_cast<double>(n1 - preflight_samples0_) / (t1 - preflight_t0_);
      if (std::abs(rate / cfg_.imu_rate_hz - 1.0) > 0.02) {
        std::ostringstream m;
        m << "preflight: IMU delivers " << rate << " samples per sensor second, expected "
          << cfg_.imu_rate_hz << " Hz (check [rig] imu_rate_hz and the IMU)";
        return abort(m.str());
      }
      if (h.gaps > preflight_gaps0_)
        return abort("preflight: IMU stream has " + std::to_string(h.gaps - preflight_gaps0_) +
                     " gap(s)");
      spdlog::info("run {}: preflight passed ({:.1f} Hz, no gaps, interlocks closed)", id_, rate);
      begin_position();
      return;
    }
    case Phase::move:
      if (pending_cmds_ == 0 && table_settled()) {
        phase_ = Phase::settle;
        deadline_t_ = kNaN;
        settled_t_ = t;
      }
      return;
    case Phase::settle:
      if (!imu_at_rest_since(t)) return;
      settled_t_ = kNaN;
      begin_windows();
      return;
    case Phase::static_window:
      if (t >= until_t_) {
        // Still until now: the alignment, if any, starts where the window ends.
        rig_.stream.append_static(StaticWindow{static_start_, t});
        spdlog::info("run {}: static window of position {} done ({} s)", id_, pos_ + 1,
                     t - static_start_);
        static_start_ = kNaN;
        if (plan_.positions[pos_].rotations.empty())
          next_position();
        else
          begin_align(t);
      }
      return;
    case Phase::align:
      if (t >= until_t_) begin_rotation();
      return;
    case Phase::rotate: {
      const double dwell_s = plan_.positions[pos_].rotations[rot_].dwell_s;
      if (std::isnan(settled_t_)) {
        if (pending_cmds_ > 0 || !table_settled()) return;
        deadline_t_ = kNaN;
        settled_t_ = t;
        // The live fit from the earliest the dwell can start.
        rig_.stream.set_step(
            {k_ + 1, align_start_, rotate_start_, settled_t_ + timing_.settle_s, dwell_s});
      }
      if (!imu_at_rest_since(t)) return;
      rotate_end_ = rest_from_t() + timing_.settle_s;
      settled_t_ = kNaN;
      until_t_ = rotate_end_ + dwell_s;
      phase_ = Phase::dwell;
      rig_.stream.set_step({k_ + 1, align_start_, rotate_start_, rotate_end_, dwell_s});
      return;
    }
    case Phase::dwell:
      if (t >= until_t_) {
        rig_.stream.append_step(
            StepWindow{k_ + 1, align_start_, rotate_start_, rotate_end_, until_t_});
        const auto live = rig_.stream.live();
        spdlog::info("run {}: step {}/{} done, live Y2 = [{:.3e} {:.3e} {:.3e}] m/s^2", id_, k_ + 1,
                     steps_total(), live.Y2[0], live.Y2[1], live.Y2[2]);
        ++k_;
        ++rot_;
        if (rot_ < static_cast<int>(plan_.positions[pos_].rotations.size())) {
          align_start_ = rotate_end_;  // this dwell is the next step's alignment window
          begin_rotation();
        } else {
          next_position();
        }
      }
      return;
    default:
      return;
  }
}

void Sequencer::next_position() {
  ++pos_;
  rot_ = 0;
  if (pos_ == static_cast<int>(plan_.positions.size()))
    end_run("completed", "");
  else
    begin_position();
}

void Sequencer::begin_windows() {
  const TimedPosition& pos = plan_.positions[pos_];
  const double t = sensor_now();
  if (pos.static_s > 0) {
    phase_ = Phase::static_window;
    static_start_ = t;
    until_t_ = t + pos.static_s;
    // The live fit leaves the previous dwell: nothing to fit while still.
    rig_.stream.set_step({k_ + 1, kNaN, kNaN, kNaN, 1.0});
  } else if (pos.rotations.empty()) {
    next_position();
  } else {
    begin_align(t);
  }
}

void Sequencer::begin_align(double t) {
  const TimedPosition& pos = plan_.positions[pos_];
  phase_ = Phase::align;
  align_start_ = t;
  until_t_ = t + pos.align_s;
  rig_.stream.set_step({k_ + 1, align_start_, kNaN, kNaN, pos.rotations[0].dwell_s});
}

void Sequencer::begin_position() {
  const auto& pos = plan_.positions[pos_];
  const auto st = rig_.table.state();
  moving_axes_.clear();
  auto self = shared_from_this();
  const uint64_t gen = ++cmd_gen_;
  pending_cmds_ = 0;
  double longest = 0;
  for (int a = 0; a < 3; ++a) {
    if (!pos.angle_rad[a]) continue;
    // The continuous angle nearest the current one that equals the plan's.
    const double cur = st.axis[a].angle_rad;
    const double want =
        *pos.angle_rad[a] + 2 * kPi * std::round((cur - *pos.angle_rad[a]) / (2 * kPi));
    target_[a] = want;
    moving_axes_.push_back(a);
    longest = std::max(longest, std::abs(want - cur));
    ++pending_cmds_;
    rig_.table.command_position(
        static_cast<Axis>(a), want, timing_.move_rate_radps, [self, gen](const std::string& e) {
          boost::asio::post(self->io_, [self, gen, e] { self->command_done(gen, e); });
        });
  }
  polls_after_cmd_ = st.polls;
  phase_ = Phase::move;
  const double t = sensor_now();
  if (pos_ == 0) rig_.stream.set_rest_window(-INFINITY, t);  // the preflight's end
  deadline_t_ =
      t +
      3.0 * (longest / timing_.move_rate_radps + timing_.move_rate_radps / timing_.accel_radps2) +
      60.0;
  spdlog::info("run {}: position {} ({} axes moving)", id_, pos_ + 1, moving_axes_.size());
}

void Sequencer::begin_rotation() {
  const TimedRotation& s = plan_.positions[pos_].rotations[rot_];
  const double t = sensor_now();
  rotate_start_ = t;
  target_[s.axis] += s.angle_rad;
  moving_axes_ = {s.axis};
  auto self = shared_from_this();
  const uint64_t gen = ++cmd_gen_;
  pending_cmds_ = 1;
  polls_after_cmd_ = rig_.table.state().polls;
  rig_.table.command_position(
      static_cast<Axis>(s.axis), target_[s.axis], s.rate_radps, [self, gen](const std::string& e) {
        boost::asio::post(self->io_, [self, gen, e] { self->command_done(gen, e); });
      });
  phase_ = Phase::rotate;
  deadline_t_ =
      t + 3.0 * (std::abs(s.angle_rad) / s.rate_radps + s.rate_radps / s.accel_radps2) + 60.0;
  rig_.stream.set_step({k_ + 1, align_start_, rotate_start_, kNaN, s.dwell_s});
}

void Sequencer::abort(const std::string& reason) {
  if (phase_ >= Phase::solve) return;
  ++cmd_gen_;
  const auto asked = std::chrono::steady_clock::now();
  auto self = shared_from_this();
  rig_.table.stop_all([self, asked](const std::string& e) {
    const auto at = std::chrono::steady_clock::now();
    boost::asio::post(self->io_, [self, asked, at, e] { self->note_abort_stop(asked, at, e); });
  });
  spdlog::warn("run {}: aborted in {} of step {}/{}: {}; axes stopped, data kept", id_,
               phase_name(phase_), k_ + 1, steps_total(), reason);
  end_run("aborted", reason);
}

void Sequencer::note_safety(const json& j) {
  safety_ = j;
  amend_outcome("safety", j);
}

void Sequencer::amend_outcome(const std::string& key, const json& value) {
  if (phase_ != Phase::done) return;  // the final write merges it
  try {
    json oc = read_json_file(dir_ / "outcome.json");
    if (!oc.is_object()) oc = json::object();
    oc[key] = value;
    write_outcome(oc);
  } catch (const std::exception& e) {
    spdlog::error("run {}: recording {}: {}", id_, key, e.what());
  }
}

void Sequencer::write_outcome(const json& oc) {
  try {
    write_json_atomic(dir_ / "outcome.json", oc);
  } catch (const std::exception& e) {
    std::error_code ec;
    if (!fs::remove(reserve_path(), ec)) throw;
    spdlog::warn("run {}: {}; writing it in the space kept for it", id_, e.what());
    write_json_atomic(dir_ / "outcome.json", oc);
  }
}

void Sequencer::note_abort_stop(std::chrono::steady_clock::time_point asked,
                                std::chrono::steady_clock::time_point at, const std::string& err) {
  // A safety record says what happened: a stop that failed is not "acknowledged".
  if (err.empty()) {
    abort_stop_ = {
        {"stop_acked", true},
        {"stop_acked_ms", std::chrono::duration<double, std::milli>(at - asked).count()}};
  } else {
    abort_stop_ = {{"stop_acked", false}, {"stop_error", err}};
    spdlog::error("run {}: the stop sent at the abort FAILED: {}", id_, err);
  }
  amend_outcome("abort_stop", abort_stop_);
}

void Sequencer::end_run(const std::string& state, const std::string& reason) {
  state_ = state;
  reason_ = reason;
  const Phase at = phase_;
  phase_ = Phase::solve;
  // A static window cut short is kept as far as it went (static.csv).
  if (at == Phase::static_window && sensor_now() > static_start_)
    rig_.stream.append_static(StaticWindow{static_start_, sensor_now()});
  peak_rss_kb_ = std::max(peak_rss_kb_, resident_kb());
  json oc = {{"state", state},
             {"reason", reason},
             {"ended", utc_now_iso()},
             {"ended_t_s", std::isnan(sensor_now()) ? json(nullptr) : json(sensor_now())},
             {"steps_done", k_},
             {"steps_total", steps_total()},
             {"phase_at_end", std::string(phase_name(at))},
             {"solve", "pending"}};
  if (!cleared_faults_.is_null()) oc["preflight_cleared_faults"] = cleared_faults_;
  if (const double t = rig_.stream.storage_error_t_s(); std::isfinite(t))
    oc["storage_error_t_s"] = t;
  outcome_ = oc;
  try {
    write_outcome(oc);
  } catch (const std::exception& e) {
    spdlog::error("run {}: {}", id_, e.what());
  }
  if (state == "completed")
    spdlog::info("run {}: all {} steps recorded; solving", id_, steps_total());
  auto self = shared_from_this();
  rig_.stream.end_recording([self](const std::string& err) {
    boost::asio::post(self->io_, [self, err] {
      if (!err.empty()) spdlog::error("run {}: closing the recording: {}", self->id_, err);
      self->solver_ = std::thread([self] { self->solve_worker(); });
    });
  });
}

void Sequencer::solve_worker() {
  // Nothing can be written to a full disk: no solve, and its reason.
  // Acceptance and the record come before report.html, which shows them.
  json records = nullptr;
  const json result =
      reason_.starts_with("storage: ")
          ? json{{"solve", "failed"},
                 {"solve_error", "not solved: the recording stopped (" + reason_ +
                                     "); free space and run `rigcal solve " + dir_.string() + "`"}}
          : solve_run_directory(
                dir_, id_, steps_total(), {cfg_.calibration_methods, cfg_.calibration_terms},
                [&](json& r, const Run& run) {
                  if (r.value("solve", "") == "done")
                    records = accept_and_record_run(dir_, cfg_, &run);
                },
                records_url(cfg_));
  boost::asio::post(io_, [self = shared_from_this(), result, records] {
    self->records_ = records;
    json oc = read_json_file(self->dir_ / "outcome.json");
    if (!oc.is_object()) oc = self->outcome_;
    oc.update(result);
    if (records.is_object()) oc.update(records);
    oc["peak_rss_kb"] = self->peak_rss_kb_;
    if (!self->safety_.is_null()) oc["safety"] = self->safety_;
    if (!self->abort_stop_.is_null()) oc["abort_stop"] = self->abort_stop_;
    if (!self->cleared_faults_.is_null()) oc["preflight_cleared_faults"] = self->cleared_faults_;
    const auto h = self->rig_.stream.health();
    oc["stream"] = {{"samples", h.samples},
                    {"gaps", h.gaps},
                    {"unfit", h.unfit - self->unfit0_},
                    {"latency_p50_us", h.latency_p50_us},
                    {"latency_p99_us", h.latency_p99_us},
                    {"latency_max_us", h.latency_max_us}};
    try {
      self->write_outcome(oc);
      std::ofstream s(self->dir_ / "summary.txt");
      s << "run " << self->id_ << ": " << self->state_
        << (self->reason_.empty() ? "" : " (" + self->reason_ + ")") << "\n"
        << "steps: " << self->k_ << "/" << self->steps_total() << "\n"
        << "solve: " << oc.value("solve", "") << " " << oc.value("solve_error", "") << "\n"
        << "imu samples: " << h.samples << ", gaps: " << h.gaps << "\n"
        << "receive-to-update latency: p50 " << h.latency_p50_us << " us, p99 " << h.latency_p99_us
        << " us, max " << h.latency_max_us << " us\n"
        << "peak resident memory while recording: " << self->peak_rss_kb_ << " kB\n";
    } catch (const std::exception& e) {
      spdlog::error("run {}: {}", self->id_, e.what());
    }
    std::error_code ec;
    fs::remove(self->reserve_path(), ec);
    if (oc.value("solve", "") == "done")
      spdlog::info("run {}: calibration written to {}", self->id_,
                   (self->dir_ / "calibration.json").string());
    if (oc.value("acceptance", "none") != "none")
      spdlog::info("run {}: acceptance {}{}", self->id_, oc.value("acceptance", ""),
                   oc.value("acceptance_error", ""));
    if (oc.value("record", "") == "failed")
      spdlog::error("run {}: not recorded: {}", self->id_, oc.value("record_error", ""));
    else if (oc.value("solve", "") != "done") {
      std::string why = oc.value("solve_error", "");
      const auto problems = oc.find("solve_problems");
      if (why.empty() && problems != oc.end() && problems->is_array() && !problems->empty()) {
        why = (*problems)[0].is_string() ? (*problems)[0].get<std::string>() : "";
        if (problems->size() > 1)
          why += " (and " + std::to_string(problems->size() - 1) + " more: report.txt)";
      }
      spdlog::warn("run {}: no calibration ({}): {}", self->id_, oc.value("solve", ""), why);
    }
    self->phase_ = Phase::done;
    if (self->on_end_) self->on_end_();
  });
}

double Sequencer::eta_sensor_s() const {
  if (phase_ >= Phase::solve) return 0;
  const double t = sensor_now();
  double eta = 0;
  for (size_t p = static_cast<size_t>(pos_); p < plan_.positions.size(); ++p) {
    const TimedPosition& pos = plan_.positions[p];
    const bool current = static_cast<int>(p) == pos_;
    const double align_s = pos.rotations.empty() ? 0.0 : pos.align_s;
    // Move, settle, static window, alignment; then the rotations from r0.
    double before = 0.5 * kPi / timing_.move_rate_radps + timing_.settle_s + pos.static_s + align_s;
    size_t r0 = 0;
    if (current) {
      // Credit the part of the current position already done.
      switch (phase_) {
        case Phase::preflight:
          before += cfg_.preflight_s - (t - phase_start_t_);
          break;
        case Phase::static_window:
          before = (until_t_ - t) + align_s;
          break;
        case Phase::align:
          before = until_t_ - t;
          break;
        case Phase::rotate:
        case Phase::dwell:
          before = 0;
          r0 = static_cast<size_t>(rot_) + 1;
          break;
        default:
          break;
      }
    }
    eta += std::max(0.0, before);
    for (size_t r = 0; r < pos.rotations.size(); ++r) {
      const TimedRotation& s = pos.rotations[r];
      const double rot =
          std::abs(s.angle_rad) / s.rate_radps + s.rate_radps / s.accel_radps2 + timing_.settle_s;
      if (current && r + 1 == r0)  // the rotation or dwell under way
        eta += phase_ == Phase::dwell ? std::max(0.0, until_t_ - t)
                                      : std::max(0.0, rot - (t - rotate_start_)) + s.dwell_s;
      else if (r >= r0)
        eta += rot + s.dwell_s;
    }
  }
  return eta;
}

json Sequencer::status() const {
  const double t = sensor_now();
  const auto live = rig_.stream.live();
  const auto h = rig_.stream.health();
  const double eta = eta_sensor_s();
  json j = {{"run", id_},
            {"state", state_},
            {"reason", reason_},
            {"phase", std::string(phase_name(phase_))},
            {"step", std::min(k_ + 1, steps_total())},
            {"steps", steps_total()},
            {"steps_done", k_},
            {"sensor_time_s", std::isnan(t) ? json(nullptr) : json(t)},
            {"elapsed_s", std::isnan(run_t0_) || std::isnan(t) ? 0.0 : t - run_t0_},
            {"eta_s", eta},
            {"eta_wall_s", h.time_scale > 0 ? eta / h.time_scale : eta},
            {"peak_rss_kb", peak_rss_kb_}};
  if (live.step == k_ + 1 && !std::isnan(live.Y2[0]))
    j["live_y2_mps2"] = {live.Y2[0], live.Y2[1], live.Y2[2]};
  else
    j["live_y2_mps2"] = nullptr;
  j["dwell_samples"] = live.step == k_ + 1 ? live.dwell_samples : 0;
  if (records_.is_object()) j.update(records_);  // acceptance, record (after the solve)
  return j;
}

std::string Sequencer::status_line() const {
  std::ostringstream o;
  o << "run " << id_ << ": ";
  if (phase_ >= Phase::solve)
    o << state_ << (reason_.empty() ? "" : " (" + reason_ + ")")
      << (phase_ == Phase::solve ? ", solving" : "");
  else
    o << "step " << std::min(k_ + 1, steps_total()) << "/" << steps_total() << " "
      << phase_name(phase_);
  return o.str();
}

}  // namespace rig::daemon
