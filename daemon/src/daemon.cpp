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

#include "rig/base/host_port.h"
#include "rig/daemon/control_server.h"
#include "rig/daemon/http_server.h"
#include "rig/daemon/imu_stream.h"
#include "rig/daemon/journal_log.h"
#include "rig/daemon/log_limit.h"
#include "rig/daemon/plan_store.h"
#include "rig/daemon/run_solve.h"
#include "rig/daemon/run_store.h"
#include "rig/daemon/sd_notify.h"
#include "rig/daemon/sequencer.h"
#include "rig/daemon/status_page.h"
#include "rig/daemon/tls.h"
#include "rig/daemon/version.h"
#include "rig/drivers/gpio.h"
#include "rig/drivers/imu_source.h"
#include "rig/drivers/safety.h"
#include "rig/drivers/turntable_registry.h"
#include "rig/proto/imu_can.h"
#include "rig/proto/plan.h"
#include "rig/proto/run_format.h"

namespace rig::daemon {

namespace asio = boost::asio;
using json = nlohmann::json;
using namespace std::chrono_literals;

namespace {
constexpr auto kControlCycle = 5ms;     // safety checks and sequencing while a run is on
constexpr auto kIdleCycle = 20ms;       // the same with no run (no axis commanded)
constexpr double kIdlePoll_s = 0.1;     // slowest turntable poll with no run (wall s)
constexpr auto kWatchPeriod = 200ms;    // progress events to watchers
constexpr auto kConnectRetry = 2000ms;  // a link that never answered is tried again
constexpr auto kRigLogInterval = 10s;   // the window of the rig's log limits (LogLimit)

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
  std::unique_ptr<HttpServer> http;  ///< [http] listen: the read-only page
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
  // update_ready()'s log: the state last logged, the last change seen.
  LogLimit rig_log{kRigLogInterval, 4};  // down and back up, and which link: at once
  std::string rig_logged = rig_error, rig_last_seen = rig_error;  // the link at fault
  bool rig_up_logged = false;
  std::chrono::steady_clock::time_point connected_at{};
  /// Driver events (EMCY, heartbeat loss: a few at once) and the poll
  /// period (re-evaluated every cycle; a run's start and end): repeats bounded.
  LogLimit driver_log{kRigLogInterval, 5}, poll_log{kRigLogInterval, 2};
  drivers::SafetyTrip trip = drivers::SafetyTrip::none;

  std::shared_ptr<Sequencer> seq;  ///< current or last run
  /// Before the first run since rigd started: the newest run in the
  /// storage directory (recorded by an earlier rigd), for status, watch
  /// and STATUS=.
  std::optional<RunEntry> stored_last;
  int log_step = 0;  ///< the STEP= of the log lines (set_log_run)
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
      const HostPort hp = parse_host_port(cfg.tcp, "[control] tcp", PortZero::any_free);
      const std::string host = hp.host;
      unsigned short port = hp.port;
      const bool tls = !cfg.tls_cert.empty();
      port =
          server.listen_tcp(host, port, tls ? make_server_tls(cfg.tls_cert, cfg.tls_key) : nullptr);
      spdlog::info("control: listening on tcp {}:{} ({}, token required)", host, port,
                   tls ? "TLS" : "plain: insecure = true");
    }
    if (!cfg.http_listen.empty()) {
      const HostPort hp = parse_host_port(cfg.http_listen, "[http] listen", PortZero::any_free);
      HttpLimits l;
      l.sessions = static_cast<size_t>(cfg.http_sessions);
      l.idle = std::chrono::milliseconds(std::lround(cfg.http_idle_timeout_s * 1000.0));
      http = std::make_unique<HttpServer>(
          io,
          [this](const HttpRequest& req) {
            const std::string current = seq && !seq->done() ? seq->id() : "";
            return serve_status_page(req, status_reply(), store.list(current));
          },
          l);
      const unsigned short port = http->listen(hp.host, hp.port);
      spdlog::info("http: read-only page on http://{}/", to_string(HostPort{hp.host, port}));
    }
  }

  /// Connects the rig once; from then on every link reconnects by itself
  /// (the turntable's worker, the IMU source, the GPIO reader) and on_tick()
  /// keeps `ready` true only while all of them answer. Until every link has
  /// answered once, each is tried in turn every kConnectRetry and the loop
  /// learns which one does not answer and why (STATUS "waiting for the
  /// rig: ...", one log line per change).
  void start_connector() {
    drivers::TurntableSettings ts;
    ts.poll_period = std::chrono::milliseconds(
        std::max<long>(1, static_cast<long>(std::lround(cfg.table_poll_s * 1000.0))));
    ts.log = [this](const std::string& m) {
      driver_log.log(spdlog::level::warn, "turntable: " + m);
    };
    ts.connect_attempts = 1;  // rigd retries itself, every kConnectRetry
    ts.response_timeout = std::chrono::milliseconds(
        std::max<long>(1, std::lround(cfg.table_response_timeout_s * 1000.0)));
    table = drivers::open_turntable(cfg.turntable, ts);
    connector = std::thread([this] {
      bool table_ok = false;
      std::unique_ptr<drivers::GpioLines> lines;
      while (!stopping) {
        std::string link = "turntable";
        try {
          if (!table_ok) {
            table->connect();
            table_ok = true;
            spdlog::info("turntable: connected to {} ({})", table->describe(),
                         table->identification());
          }
          link = "gpio";
          if (!lines) {
            lines = drivers::open_gpio(cfg.gpio);
            spdlog::info("gpio: {}", lines->describe());
          }
          link = "imu";
          auto src = drivers::open_imu_source(
              cfg.imu, proto::imu::load_imu_decoder({cfg.imu_dbc, cfg.imu_map}));
          spdlog::info("imu: streaming from {}", src->describe());
          if (const std::string w = src->link_warning(); !w.empty()) spdlog::warn("imu: {}", w);
          asio::post(io, [this, s = std::shared_ptr<drivers::ImuSource>(std::move(src)),
                          g = std::shared_ptr<drivers::GpioLines>(std::move(lines))]() mutable {
            on_rig_connected(s, std::move(g));
          });
          return;
        } catch (const std::exception& e) {
          asio::post(io, [this, m = link + " not answering: " + e.what()] {
            rig_error = m;
            update_ready();
          });
          for (int i = 0; i < kConnectRetry / 100ms && !stopping; ++i)
            std::this_thread::sleep_for(100ms);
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
    connected_at = std::chrono::steady_clock::now();
    update_ready();
  }

  /// "" while the turntable, the IMU and the GPIO lines all answer, else
  /// what does not.
  std::string rig_fault() const {
    const auto st = table->state();
    if (!st.connected) return "turntable not answering: " + st.last_error;
    const auto h = stream->health();
    if (!h.link_error.empty()) return "imu link down: " + h.link_error;
    if (h.since_last_s > cfg.imu_timeout_s)
      return h.samples == 0 ? "imu: no sample yet" : "imu silent";
    if (!gpio->connected()) return "gpio lines not answering (" + gpio->describe() + ")";
    return "";
  }
  /// Follows rig_fault() (before the first connection: the connector's
  /// rig_error) and logs its changes: one line when the rig is not ready
  /// (or another link is at fault), one when every link answers (again).
  /// At most four lines per kRigLogInterval (a flapping link); a change
  /// held back is logged once the interval has passed, so the newest line
  /// tells the truth.
  void update_ready() {
    const auto now = std::chrono::steady_clock::now();
    if (rig_connected) {
      const std::string why = rig_fault();
      rig_ready = why.empty();
      rig_error = why;
      was_ready = was_ready || rig_ready;
      // The first samples take a moment after the links connect: no line
      // for that unless it lasts.
      if (!was_ready && now - connected_at < 3s) return;
    }
    // A line per change of the link at fault ("turntable", "imu", "gpio";
    // "" = none), not per change of its error's wording.
    const std::string link = rig_error.substr(0, rig_error.find_first_of(" :"));
    if (link == rig_logged) return;
    const bool changed = link != rig_last_seen;
    rig_last_seen = link;
    if (!changed && !rig_log.due(now)) return;  // a change held back: wait for the interval
    const std::string line =
        rig_ready
            ? std::string(rig_up_logged ? "rig ready again" : "rig ready") + ": every link answers"
            : "rig not ready: " + rig_error +
                  (was_ready ? "" : "; rigd retries, runs start once every link answers");
    const auto level = rig_ready   ? spdlog::level::info
                       : was_ready ? spdlog::level::err
                                   : spdlog::level::warn;
    if (rig_log.log(level, line, now)) {
      rig_logged = link;
      rig_up_logged = rig_up_logged || rig_ready;
    }
  }

  // ---- loop -----------------------------------------------------------------
  /// Idle, the cycle only watches the links and the safety lines (a GPIO
  /// backend with a thread of its own wakes it at once on a change).
  std::chrono::milliseconds control_cycle() const {
    return seq && !seq->done() ? kControlCycle : kIdleCycle;
  }
  void arm_tick() {
    tick_timer.expires_after(control_cycle());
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
        // A lost link has no line change to measure from.
        trip_line_change =
            trip == drivers::SafetyTrip::gpio_link_lost ? std::nullopt : gpio->last_change();
      }
    }
    if (seq && !seq->done()) {
      seq->tick(trip, guard ? guard->reason() : std::string());
      const int step = std::min(seq->step(), seq->steps_total());
      if (step != log_step && !seq->done()) set_log_run(seq->id(), log_step = step);
    }
    const auto now = std::chrono::steady_clock::now();
    adapt_table_poll();  // cheap: a few loads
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
              {"control_cycle_ms", ms(control_cycle())}};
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

  /// One table poll is one table.csv row: while a run is under way (its
  /// preflight and moves as well as its recording: in-position and faults
  /// are seen by these polls), poll at table_rate_hz in sensor time, i.e.
  /// faster when the IMU's clock outruns the wall (an emulator at a time
  /// scale), never slower than table_poll_s (wall); idle (no run, no axis
  /// commanded), at table_poll_s or kIdlePoll_s, whichever is slower.
  void adapt_table_poll() {
    if (!table || !stream) return;
    const bool running = seq && !seq->done();
    const double scale = running ? stream->time_scale() : 0.0;
    double period_s = running ? cfg.table_poll_s : std::max(cfg.table_poll_s, kIdlePoll_s);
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
      poll_log.log(spdlog::level::info,
                   scale > 0 ? fmt::format("turntable: polling every {} us (time scale {:.1f}, "
                                           "{:.0f} rows per sensor s)",
                                           us.count(), scale, cfg.table_rate_hz)
                             : fmt::format("turntable: polling every {} us (idle)", us.count()));
  }

  std::string status_line() const {
    if (!rig_ready) return "waiting for the rig: " + rig_error;
    if (seq && !seq->done()) return seq->status_line();
    if (seq) return "idle; last " + seq->status_line();
    if (stored_last)
      return "idle; last run " + stored_last->id + ": " + stored_last->state +
             (stored_last->reason.empty() ? "" : " (" + stored_last->reason + ")");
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
  /// The "end" event of `watch`: of a run as listed, or of the current one.
  static json end_event(const RunEntry& e) {
    return {{"event", "end"},
            {"run", e.id},
            {"state", e.state},
            {"reason", e.reason},
            {"steps_done", e.steps_done},
            {"steps", e.steps_total},
            {"calibration", e.has_calibration}};
  }
  json end_event() const {
    RunEntry e;
    e.id = seq->id();
    e.state = seq->state();
    e.reason = seq->reason();
    e.steps_done = seq->steps_total() > 0 ? seq->status().value("steps_done", 0) : 0;
    e.steps_total = seq->steps_total();
    e.has_calibration = std::filesystem::exists(store.dir_of(seq->id()) / "calibration.json");
    return end_event(e);
  }
  void on_run_end() {
    set_log_run("", log_step = 0);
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
            {"status", h.status},
            {"status_text", proto::imu::status_text(h.status)},
            {"unfit", h.unfit},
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

  json status_reply() {
    json r = {{"ok", true}, {"rigd", kVersion}, {"rig", rig_json()}, {"rss_kb", resident_kb()}};
    r["run"] = seq ? seq->status() : json(nullptr);
    r["active"] = seq && !seq->done();
    if (!seq) r["last_run"] = stored_last ? stored_last->to_json() : json(nullptr);
    return r;
  }

  json handle(const json& req, const std::shared_ptr<Session>& sess) {
    const std::string cmd = req["cmd"];
    if (cmd == "status") return status_reply();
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
      if (!seq && !stored_last) return error_reply("no_run", "no run has been recorded yet");
      if (!seq) {
        sess->send({{"ok", true}, {"run", stored_last->id}, {"ended", true}});
        return end_event(*stored_last);
      }
      json r = {{"ok", true}, {"run", seq->id()}};
      if (seq->done()) {
        r["ended"] = true;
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
      json newest;  ///< the newest run, when it is not the one answered
      if (req.contains("run")) {
        if (!req["run"].is_string()) return error_reply("bad_request", "\"run\" must be a string");
        id = req["run"];
      } else {
        const auto runs = store.list(seq && !seq->done() ? seq->id() : "");
        for (const auto& e : runs)
          if (e.has_calibration) {
            id = e.id;
            break;
          }
        if (id.empty()) return error_reply("no_result", "no run has a calibration yet");
        if (id != runs.front().id) newest = runs.front().to_json();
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
      json r = {{"ok", true},
                {"run", id},
                {"outcome", read_json_file(dir / "outcome.json")},
                {"calibration", cal},
                {"report", ss.str()}};
      if (!newest.is_null()) r["newest_run"] = newest;
      if (const json acc = read_json_file(dir / "acceptance.json"); acc.is_object())
        r["acceptance"] = acc;  // its table is in the report too
      return r;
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
      else if (k == "serial" || k == "model") {
        if (!v.is_string())
          return error_reply("bad_request", "option \"" + k + "\" must be a string");
        if (const std::string p = unit_id_problem(v.get<std::string>()); !p.empty())
          return error_reply("bad_request", "option \"" + k + "\" " + p);
      } else
        return error_reply("bad_request", "option \"" + k +
                                              "\" is unknown; use align_s, dwell_s, rate_dps, "
                                              "plan, label, serial or model");
      if (!ok)
        return error_reply("bad_request", "option \"" + k + "\" has a bad value (" + v.dump() +
                                              "); numbers must be > 0, plan and label strings");
    }
    if (timing.name == kBuiltinPlan) return begin_run(equal_interval_plan(), timing, opts);
    if (const std::string p = plan_name_problem(timing.name); !p.empty())
      return error_reply("bad_plan", "plan \"" + timing.name + "\" " + p + "; give \"" +
                                         kBuiltinPlan +
                                         "\" or the name of a plan file in rigd's plan directory");
    // The file is read on the plan reader; the loop keeps serving meanwhile.
    plan_loading = true;
    sess->defer();
    asio::post(plan_reader, [this, sess, timing, opts, dir = cfg.plan_dir] {
      std::optional<Plan> plan;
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
    if (const unsigned bits = stream->health().status & proto::imu::kStatusFaulted)
      return error_reply("imu_not_ready", "the IMU flags its samples " +
                                              proto::imu::status_text(bits) +
                                              " (status bits, proto/imu-can.md): its data are "
                                              "not for navigation; start once it clears "
                                              "(rigctl status: rig.imu.status_text)");
    if (plan_loading)
      return error_reply("busy", "another start is reading its plan file; try again");
    if (seq && !seq->done())
      return error_reply("busy", "run " + seq->id() + " is in progress (" + seq->status_line() +
                                     "); abort it or wait for it to finish");
    return nullptr;
  }
  json begin_run(Plan plan, const PlanConfig& timing, const json& opts) {
    if (json refused = start_refused(); !refused.is_null()) return refused;
    if (seq) seq->join();
    const std::string id = store.new_id();
    set_log_run(id, log_step = 1);
    auto s = std::make_shared<Sequencer>(io, RigHandles{*table, *stream}, cfg, std::move(plan),
                                         timing, id, store.dir_of(id), [this] { on_run_end(); });
    try {
      s->start(opts);
    } catch (const std::exception& e) {
      set_log_run("", log_step = 0);
      return error_reply("storage", e.what());
    }
    seq = s;
    adapt_table_poll();  // the recording's poll rate from its first row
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
      if (http) http->close();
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
  if (const auto runs = d.store.list(""); !runs.empty()) d.stored_last = runs.front();
  d.open_listeners();
  d.start_connector();
  d.signals.async_wait([&d](boost::system::error_code ec, int) {
    if (!ec) d.shutdown();
  });
  // Started: the control socket answers (status, runs, result) whether or
  // not the rig does; STATUS says what rigd waits for.
  d.notifier.ready("waiting for the rig: connecting");
  d.arm_tick();
  d.arm_watch();
  d.arm_watchdog();
  d.io.run();
  if (d.connector.joinable()) d.connector.join();
  if (d.seq) d.seq->join();
  return 0;
}

}  // namespace rig::daemon
