#include "rig/daemon/daemon.h"

#include <spdlog/spdlog.h>

#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/thread_pool.hpp>
#include <fstream>
#include <optional>
#include <sstream>
#include <thread>

#include "rig/calib/plan.h"
#include "rig/calib/run_format.h"
#include "rig/daemon/control_server.h"
#include "rig/daemon/imu_stream.h"
#include "rig/daemon/plan_store.h"
#include "rig/daemon/run_solve.h"
#include "rig/daemon/run_store.h"
#include "rig/daemon/sd_notify.h"
#include "rig/daemon/sequencer.h"
#include "rig/daemon/tls.h"
#include "rig/daemon/version.h"
#include "rig/drivers/gpio.h"
#include "rig/drivers/imu_source.h"
#include "rig/drivers/safety.h"
#include "rig/drivers/turntable_registry.h"

namespace rig::daemon {

namespace asio = boost::asio;
using json = nlohmann::json;
using namespace std::chrono_literals;

namespace {
constexpr auto kControlCycle = 5ms;   // safety checks and sequencing
constexpr auto kWatchPeriod = 200ms;  // progress events to watchers

ControlLimits control_limits(const Config& c) {
  ControlLimits l;
  l.idle = std::chrono::milliseconds(std::lround(c.idle_timeout_s * 1000.0));
  return l;
}

json num_or_null(double v) {
  return std::isfinite(v) ? json(v) : json(nullptr);
}
}  // namespace

struct Daemon::Impl {
  explicit Impl(Config c)
      : cfg(std::move(c)),
        store(cfg.storage_dir),
        server(
            io, [this](const json& r, const std::shared_ptr<Session>& s) { return handle(r, s); },
            cfg.token, control_limits(cfg)) {}

  Config cfg;
  asio::io_context io;
  /// Reads plan files off the event loop (one at a time); destroyed, and
  /// so joined, before `io`.
  asio::thread_pool plan_reader{1};
  bool plan_loading = false;  ///< a start waits for its plan file
  RunStore store;
  ControlServer server;
  Notifier notifier;
  asio::steady_timer tick_timer{io}, watch_timer{io}, wd_timer{io};
  asio::signal_set signals{io, SIGTERM, SIGINT};

  std::unique_ptr<drivers::Turntable> table;
  std::unique_ptr<drivers::ImuSource> imu;
  std::shared_ptr<drivers::GpioLines> gpio;  ///< opened by the connector with the rig
  std::unique_ptr<drivers::SafetyGuard> guard;
  // The newest trip, for its latency record (steady_clock).
  std::chrono::steady_clock::time_point trip_seen_at{};
  std::optional<drivers::GpioChange> trip_line_change;
  std::unique_ptr<ImuStream> stream;
  std::thread connector;
  std::atomic<bool> stopping{false};
  bool rig_connected = false;  ///< the connector got every link once
  bool rig_ready = false;      ///< every link answers now (on_tick)
  bool was_ready = false;      ///< rig_ready has been true once
  std::string rig_error = "connecting";
  drivers::SafetyTrip trip = drivers::SafetyTrip::none;

  std::shared_ptr<Sequencer> seq;  ///< current or last run
  std::vector<std::weak_ptr<Session>> watchers;
  std::string last_status;
  std::chrono::steady_clock::time_point last_status_at{};
  std::chrono::microseconds table_poll_us{0};

  // ---- start-up -------------------------------------------------------------
  void open_listeners() {
    if (!cfg.unix_socket.empty()) {
      server.listen_unix(cfg.unix_socket);
      spdlog::info("control: listening on {}", cfg.unix_socket);
    }
    if (!cfg.tcp.empty()) {
      std::string host;
      unsigned short port = 0;
      split_host_port(cfg.tcp, "[control] tcp", host, port);
      const bool tls = !cfg.tls_cert.empty();
      port =
          server.listen_tcp(host, port, tls ? make_server_tls(cfg.tls_cert, cfg.tls_key) : nullptr);
      spdlog::info("control: listening on tcp {}:{} ({}, token required)", host, port,
                   tls ? "TLS" : "plain: insecure = true");
    }
  }

  /// Connects the rig once; from then on every link reconnects by itself
  /// (the turntable's worker, the IMU source, the GPIO reader) and on_tick()
  /// keeps `ready` true only while all of them answer.
  void start_connector() {
    drivers::TurntableSettings ts;
    ts.poll_period = std::chrono::milliseconds(
        std::max<long>(1, static_cast<long>(std::lround(cfg.table_poll_s * 1000.0))));
    ts.log = [](const std::string& m) { spdlog::warn("turntable: {}", m); };
    table = drivers::open_turntable(cfg.turntable, ts);
    connector = std::thread([this] {
      bool table_ok = false;
      std::unique_ptr<drivers::GpioLines> lines;
      while (!stopping) {
        try {
          if (!table_ok) {
            table->connect();
            table_ok = true;
            spdlog::info("turntable: connected to {} ({})", table->describe(),
                         table->identification());
          }
          if (!lines) {
            lines = drivers::open_gpio(cfg.gpio);
            spdlog::info("gpio: {}", lines->describe());
          }
          auto src = drivers::open_imu_source(cfg.imu);
          spdlog::info("imu: streaming from {}", src->describe());
          asio::post(io, [this, s = std::shared_ptr<drivers::ImuSource>(std::move(src)),
                          g = std::shared_ptr<drivers::GpioLines>(std::move(lines))]() mutable {
            on_rig_connected(s, std::move(g));
          });
          return;
        } catch (const std::exception& e) {
          asio::post(io, [this, m = std::string(e.what())] {
            if (m != rig_error) spdlog::warn("rig not reachable: {}; retrying", m);
            rig_error = m;
            notifier.status("waiting for the rig: " + m);
          });
          for (int i = 0; i < 20 && !stopping; ++i) std::this_thread::sleep_for(100ms);
        }
      }
    });
  }

  std::shared_ptr<drivers::ImuSource> imu_keep;
  void on_rig_connected(std::shared_ptr<drivers::ImuSource> src,
                        std::shared_ptr<drivers::GpioLines> lines) {
    imu_keep = std::move(src);
    gpio = std::move(lines);
    guard = std::make_unique<drivers::SafetyGuard>(*gpio, *table);
    // The stop sent at a trip: its acknowledgement time, for the latency record.
    guard->on_stop_done = [this](const std::string& err) {
      const auto at = std::chrono::steady_clock::now();
      asio::post(io, [this, at, err] { on_trip_stop_done(at, err); });
    };
    // A backend with its own thread (sim:) wakes the control cycle at once.
    gpio->on_change([this] { asio::post(io, [this] { on_tick(); }); });
    stream = std::make_unique<ImuStream>(*imu_keep, cfg.imu_rate_hz, cfg.site());
    stream->start();
    rig_connected = true;
    rig_error = "waiting for the first IMU sample";
    notifier.ready("ready: listening, rig reachable, idle");
    spdlog::info("rigd ready");
    update_ready();
  }

  /// "" while the turntable, the IMU and the GPIO lines all answer, else
  /// what does not.
  std::string rig_fault() const {
    const auto st = table->state();
    if (!st.connected) return "turntable not answering: " + st.last_error;
    const auto h = stream->health();
    if (!h.link_error.empty()) return "imu link down: " + h.link_error;
    if (h.since_last_s > cfg.imu_timeout_s) return "imu silent";
    if (!gpio->connected()) return "gpio lines not answering (" + gpio->describe() + ")";
    return "";
  }
  void update_ready() {
    if (!rig_connected) return;
    const std::string why = rig_fault();
    if (why.empty() == rig_ready && why == rig_error) return;
    if (why.empty())
      spdlog::info("rig ready{}: every link answers", was_ready ? " again" : "");
    else if (rig_ready)
      spdlog::error("rig not ready: {}", why);
    rig_ready = why.empty();
    was_ready = was_ready || rig_ready;
    rig_error = why;
  }

  // ---- loop -----------------------------------------------------------------
  void arm_tick() {
    tick_timer.expires_after(kControlCycle);
    tick_timer.async_wait([this](boost::system::error_code ec) {
      if (ec) return;
      on_tick();
      arm_tick();
    });
  }
  void on_tick() {
    update_ready();
    if (guard) {
      const bool ok = rig_ready;
      const drivers::SafetyTrip was = trip;
      const auto read_at = std::chrono::steady_clock::now();  // before the stop is sent
      trip = guard->poll(ok);
      if (was == drivers::SafetyTrip::none && trip != drivers::SafetyTrip::none) {
        trip_seen_at = read_at;
        trip_line_change = gpio->last_change();
      }
    }
    if (seq && !seq->done()) seq->tick(trip);
    const auto now = std::chrono::steady_clock::now();
    adapt_table_poll();  // cheap: a few loads; a run may start right after the rig is up
    if (now - last_status_at > 1s) {
      last_status_at = now;
      const std::string s = status_line();
      if (s != last_status) {
        last_status = s;
        notifier.status(s);
      }
    }
  }
  /// The stop sent at a GPIO trip was acknowledged by the table at `at`:
  /// logs the latencies from the line's change and files them with the run.
  void on_trip_stop_done(std::chrono::steady_clock::time_point at, const std::string& err) {
    auto ms = [](std::chrono::steady_clock::duration d) {
      return std::chrono::duration<double, std::milli>(d).count();
    };
    json j = {{"trip", std::string(drivers::safety_trip_name(trip))},
              {"stop_acked", err.empty()},
              {"control_cycle_ms", ms(kControlCycle)}};
    if (!err.empty()) {
      // A safety record must not claim what did not happen: no latency.
      j["stop_error"] = err;
      spdlog::error("safety: {} detected but the stop FAILED: {}", j["trip"].get<std::string>(),
                    err);
      if (seq) seq->note_safety(j);
      return;
    }
    j["detect_to_stop_acked_ms"] = ms(at - trip_seen_at);
    std::string from_line;
    if (trip_line_change) {
      const std::chrono::steady_clock::time_point line{
          std::chrono::nanoseconds(trip_line_change->mono_ns)};
      j["line_t_s"] = trip_line_change->t_s;
      j["line_to_detect_ms"] = ms(trip_seen_at - line);
      j["line_to_stop_acked_ms"] = ms(at - line);
      from_line = fmt::format(", {:.3f} ms after the line changed (at {:.6f} s simulated)",
                              ms(at - line), trip_line_change->t_s);
    }
    spdlog::warn("safety: {} stop acknowledged by the table {:.3f} ms after detection{}",
                 j["trip"].get<std::string>(), ms(at - trip_seen_at), from_line);
    if (seq) seq->note_safety(j);
  }

  /// One table poll is one table.csv row: poll at table_rate_hz in sensor
  /// time, i.e. faster when the IMU's clock outruns the wall (an emulator
  /// at a time scale), never slower than table_poll_s (wall).
  void adapt_table_poll() {
    if (!table || !stream) return;
    const double scale = stream->health().time_scale;
    double period_s = cfg.table_poll_s;
    if (scale > 0) period_s = std::min(period_s, 1.0 / (cfg.table_rate_hz * scale));
    const auto us = std::chrono::microseconds(std::lround(period_s * 1e6));
    if (us == table_poll_us) return;
    // Small changes of the measured scale are not worth a log line.
    const bool log = table_poll_us.count() == 0 ||
                     std::abs(static_cast<double>(us.count() - table_poll_us.count())) >
                         0.2 * static_cast<double>(table_poll_us.count());
    if (!log && us > table_poll_us) return;
    table_poll_us = us;
    table->set_poll_period(us);
    if (log)
      spdlog::info("turntable: polling every {} us (time scale {:.1f}, {:.0f} rows per sensor s)",
                   us.count(), scale, cfg.table_rate_hz);
  }

  std::string status_line() const {
    if (!rig_ready) return "waiting for the rig: " + rig_error;
    if (seq && !seq->done()) return seq->status_line();
    if (seq) return "idle; last " + seq->status_line();
    return "idle";
  }
  void arm_watch() {
    watch_timer.expires_after(kWatchPeriod);
    watch_timer.async_wait([this](boost::system::error_code ec) {
      if (ec) return;
      if (seq && !seq->done() && !watchers.empty()) {
        json ev = seq->status();
        ev["event"] = "progress";
        ev["stream"] = stream_json();
        broadcast(ev);
      }
      arm_watch();
    });
  }
  void arm_watchdog() {
    const auto iv = notifier.watchdog_interval();
    if (iv.count() == 0) return;
    wd_timer.expires_after(iv / 2);
    wd_timer.async_wait([this](boost::system::error_code ec) {
      if (ec) return;
      notifier.watchdog();
      arm_watchdog();
    });
  }
  void broadcast(const json& ev) {
    std::erase_if(watchers, [](const std::weak_ptr<Session>& w) {
      auto s = w.lock();
      return !s || !s->open();
    });
    for (auto& w : watchers)
      if (auto s = w.lock()) s->send(ev);
  }
  json end_event() const {
    return {{"event", "end"},
            {"run", seq->id()},
            {"state", seq->state()},
            {"reason", seq->reason()},
            {"steps_done", seq->steps_total() > 0 ? seq->status()["steps_done"] : json(0)},
            {"steps", seq->steps_total()},
            {"calibration", std::filesystem::exists(store.dir_of(seq->id()) / "calibration.json")}};
  }
  void on_run_end() {
    broadcast(end_event());
    watchers.clear();
    notifier.status(status_line());
  }

  // ---- requests -------------------------------------------------------------
  json stream_json() const {
    if (!stream) return nullptr;
    const auto h = stream->health();
    return {{"samples", h.samples},
            {"gaps", h.gaps},
            {"lost", h.lost},
            {"bad", h.bad},
            {"rate_hz", h.rate_hz},
            {"wall_rate_hz", h.wall_rate_hz},
            {"time_scale", h.time_scale},
            {"sensor_time_s", num_or_null(h.last_t_s)},
            {"since_last_s", h.since_last_s},
            {"latency_p50_us", h.latency_p50_us},
            {"latency_p99_us", h.latency_p99_us},
            {"latency_max_us", h.latency_max_us},
            {"latency_samples", h.latency_count},
            {"link_error", h.link_error}};
  }
  json rig_json() const {
    json j = {{"ready", rig_ready}, {"error", rig_error}};
    if (table) {
      const auto st = table->state();
      j["turntable"] = {
          {"connected", st.connected},
          {"angles_deg",
           {st.axis[0].angle_rad / kDeg, st.axis[1].angle_rad / kDeg, st.axis[2].angle_rad / kDeg}},
          {"estop", st.estop},
          {"interlock_closed", st.interlock_closed},
          {"watchdog_lapsed", st.watchdog_lapsed},
          {"reconnects", st.reconnects},
          {"last_error", st.last_error}};
    }
    if (gpio)
      j["gpio"] = {{"spec", gpio->describe()},
                   {"connected", gpio->connected()},
                   {"trip", std::string(drivers::safety_trip_name(trip))}};
    j["imu"] = stream_json();
    return j;
  }

  json handle(const json& req, const std::shared_ptr<Session>& sess) {
    const std::string cmd = req["cmd"];
    if (cmd == "status") {
      json r = {{"ok", true}, {"rigd", kVersion}, {"rig", rig_json()}, {"rss_kb", resident_kb()}};
      r["run"] = seq ? seq->status() : json(nullptr);
      r["active"] = seq && !seq->done();
      return r;
    }
    if (cmd == "start") return start(req, sess);
    if (cmd == "abort") {
      if (!seq || !seq->recording()) return error_reply("no_run", "no run is being recorded");
      std::string reason = "requested";
      if (req.contains("reason") && req["reason"].is_string())
        reason = "requested: " + req["reason"].get<std::string>();
      seq->abort(reason);
      return {{"ok", true}, {"run", seq->id()}, {"state", seq->state()}, {"reason", seq->reason()}};
    }
    if (cmd == "watch") {
      if (!seq) return error_reply("no_run", "no run has been started since rigd started");
      json r = {{"ok", true}, {"run", seq->id()}};
      if (seq->done()) {
        sess->send(r);
        return end_event();
      }
      watchers.push_back(sess);
      return r;
    }
    if (cmd == "runs") {
      json list = json::array();
      for (const auto& e : store.list(seq && !seq->done() ? seq->id() : ""))
        list.push_back(e.to_json());
      return {{"ok", true}, {"runs", list}};
    }
    if (cmd == "result") {
      std::string id;
      if (req.contains("run")) {
        if (!req["run"].is_string()) return error_reply("bad_request", "\"run\" must be a string");
        id = req["run"];
      } else {
        for (const auto& e : store.list(""))
          if (e.has_calibration) {
            id = e.id;
            break;
          }
        if (id.empty()) return error_reply("no_result", "no run has a calibration yet");
      }
      if (id.find('/') != std::string::npos || id.find("..") != std::string::npos)
        return error_reply("bad_request", "\"run\" must be a run id from \"runs\"");
      const auto dir = store.dir_of(id);
      const json cal = read_json_file(dir / "calibration.json");
      if (!cal.is_object())
        return error_reply("no_result", "run " + id + " has no calibration.json");
      std::ifstream rep(dir / "report.txt");
      std::stringstream ss;
      ss << rep.rdbuf();
      return {{"ok", true},
              {"run", id},
              {"outcome", read_json_file(dir / "outcome.json")},
              {"calibration", cal},
              {"report", ss.str()}};
    }
    return error_reply("unknown_cmd", "\"" + cmd +
                                          "\" is not a command; use start, status, watch, abort, "
                                          "runs or result");
  }

  json start(const json& req, const std::shared_ptr<Session>& sess) {
    if (json refused = start_refused(); !refused.is_null()) return refused;
    PlanConfig timing = cfg.plan;
    json opts = req.value("options", json::object());
    if (!opts.is_object()) return error_reply("bad_request", "\"options\" must be an object");
    for (const auto& item : opts.items()) {
      // Named references, not a structured binding: the lambda below
      // captures them (clang-14 cannot capture a binding).
      const std::string& k = item.key();
      const json& v = item.value();
      auto positive = [&](double& out, double scale) -> bool {
        if (!v.is_number() || !(v.get<double>() > 0) || !std::isfinite(v.get<double>()))
          return false;
        out = v.get<double>() * scale;
        return true;
      };
      bool ok = true;
      if (k == "align_s")
        ok = positive(timing.align_s, 1.0);
      else if (k == "dwell_s")
        ok = positive(timing.dwell_s, 1.0);
      else if (k == "rate_dps")
        ok = positive(timing.rate_radps, kDeg);
      else if (k == "plan") {
        ok = v.is_string();
        if (ok) timing.name = v.get<std::string>();
      } else if (k == "label")
        ok = v.is_string();
      else
        return error_reply("bad_request", "option \"" + k +
                                              "\" is unknown; use align_s, dwell_s, rate_dps, "
                                              "plan or label");
      if (!ok)
        return error_reply("bad_request", "option \"" + k + "\" has a bad value (" + v.dump() +
                                              "); numbers must be > 0, plan and label strings");
    }
    if (timing.name == kBuiltinPlan) return begin_run(calib::equal_interval_plan(), timing, opts);
    if (const std::string p = plan_name_problem(timing.name); !p.empty())
      return error_reply("bad_plan", "plan \"" + timing.name + "\" " + p + "; give \"" +
                                         kBuiltinPlan +
                                         "\" or the name of a plan file in rigd's plan directory");
    // The file is read on the plan reader; the loop keeps serving meanwhile.
    plan_loading = true;
    sess->defer();
    asio::post(plan_reader, [this, sess, timing, opts, dir = cfg.plan_dir] {
      std::optional<calib::Plan> plan;
      std::string error;
      try {
        plan = load_plan(dir, timing.name);
      } catch (const std::exception& e) {
        error = e.what();
      }
      asio::post(io, [this, sess, timing, opts, plan = std::move(plan), error]() mutable {
        plan_loading = false;
        sess->complete(plan ? begin_run(std::move(*plan), timing, opts)
                            : error_reply("bad_plan", error));
      });
    });
    return nullptr;
  }
  /// Why a run cannot start now (null: it can).
  json start_refused() const {
    if (!rig_ready) return error_reply("rig_not_ready", "the rig is not reachable: " + rig_error);
    if (plan_loading)
      return error_reply("busy", "another start is reading its plan file; try again");
    if (seq && !seq->done())
      return error_reply("busy", "run " + seq->id() + " is in progress (" + seq->status_line() +
                                     "); abort it or wait for it to finish");
    return nullptr;
  }
  json begin_run(calib::Plan plan, const PlanConfig& timing, const json& opts) {
    if (json refused = start_refused(); !refused.is_null()) return refused;
    if (seq) seq->join();
    const std::string id = store.new_id();
    auto s = std::make_shared<Sequencer>(io, RigHandles{*table, *stream}, cfg, std::move(plan),
                                         timing, id, store.dir_of(id), [this] { on_run_end(); });
    try {
      s->start(opts);
    } catch (const std::exception& e) {
      return error_reply("storage", e.what());
    }
    seq = s;
    notifier.status(seq->status_line());
    return {{"ok", true},
            {"run", id},
            {"dir", store.dir_of(id).string()},
            {"steps", seq->steps_total()}};
  }

  void shutdown() {
    spdlog::info("rigd stopping");
    notifier.stopping();
    stopping = true;
    if (seq && seq->recording()) seq->abort("rigd stopping");
    // Give the recording a moment to close, then stop the loop.
    auto t = std::make_shared<asio::steady_timer>(io, 300ms);
    t->async_wait([this, t](boost::system::error_code) {
      server.close();
      tick_timer.cancel();
      watch_timer.cancel();
      wd_timer.cancel();
      io.stop();
    });
  }
};

Daemon::Daemon(Config cfg) : impl_(std::make_unique<Impl>(std::move(cfg))) {}

Daemon::~Daemon() {
  impl_->stopping = true;
  if (impl_->connector.joinable()) impl_->connector.join();
  if (impl_->seq) impl_->seq->join();
  if (impl_->stream) impl_->stream->stop();
}

int Daemon::run() {
  Impl& d = *impl_;
  d.store.ensure();
  for (const auto& id : settle_interrupted_solves(d.cfg.storage_dir))
    spdlog::warn("run {}: its end-of-run solve was cut short (rigd stopped); marked failed", id);
  d.open_listeners();
  d.start_connector();
  d.signals.async_wait([&d](boost::system::error_code ec, int) {
    if (!ec) d.shutdown();
  });
  d.notifier.status("listening; connecting to the rig");
  d.arm_tick();
  d.arm_watch();
  d.arm_watchdog();
  d.io.run();
  if (d.connector.joinable()) d.connector.join();
  if (d.seq) d.seq->join();
  return 0;
}

}  // namespace rig::daemon
