#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <optional>
#include <string_view>
#include <thread>

#include "rig/base/cli_util.h"
#include "rig/base/units.h"
#include "rig/drivers/turntable_registry.h"
#include "rig/proto/csv.h"
#include "rig/proto/imu_dbc_encoder.h"
#include "rig/proto/imu_decoder.h"
#include "rig/proto/run_format.h"
#include "rig/sim/pacer.h"
#include "rig/sim/record.h"
#include "rig/sim/scenario.h"
#include "rig/sim/serve/can_server.h"
#include "rig/sim/serve/emulated_rig.h"
#include "rig/sim/serve/gpio_server.h"
#include "rig/sim/serve/serve.h"
#include "rig/sim/serve/serve_status.h"
#include "rig/sim/serve/turntable_registry.h"

namespace rig::sim::serve {

namespace {
volatile std::sig_atomic_t g_stop = 0, g_estop = 0, g_interlock_open = 0;
void on_signal(int) {
  g_stop = 1;
}
void on_usr1(int) {
  g_estop = 1;
}
void on_usr2(int) {
  g_interlock_open = 1;
}

struct ServeArgs {
  std::string scenario = "paper";
  uint64_t seed = 1;
  std::string turntable = "modbus-tcp:127.0.0.1:1502";
  std::string imu = "socketcand:127.0.0.1:29536:can0";
  double time_scale = 1.0;
  double imu_latency_s = 0.0;
  std::optional<double> imu_rate_hz;
  std::string imu_dbc, imu_map;  ///< send the IMU in this map's layout
  std::optional<double> latitude_deg;
  std::string word_order = "high-first";
  std::string truth_out;
  double duration_s = 0.0;
  std::vector<std::string> turntable_faults;  ///< --turntable-fault: canopen_serve.h, scpi_serve.h
  std::vector<std::string> imu_status;        ///< --imu-status BITS@FROM:TO
  std::string gpio;        ///< rig-gpio/1 listen address ("" = no GPIO lines served)
  std::string status_out;  ///< the table's state, rewritten every kStatusEvery ("" = none)
};
constexpr auto kStatusEvery = std::chrono::milliseconds(20);  // wall

/// --imu-status BITS@FROM:TO: the status bits (1..255, proto/imu-can.md)
/// on the samples in (FROM, TO] simulated seconds.
PublisherOptions::StatusWindow parse_imu_status(const std::string& text) {
  const std::string fix =
      "; give BITS@FROM:TO, e.g. 64@0:5 (warm-up for the first 5 s) or 1@300:301 (a gyro fault)";
  const size_t at = text.find('@'), colon = text.find(':', at == std::string::npos ? 0 : at);
  if (at == std::string::npos || colon == std::string::npos)
    throw InputError("--imu-status \"" + text + "\": not BITS@FROM:TO" + fix);
  const auto number = [&](std::string_view f, const char* what) {
    double v = 0;
    if (!parse_finite_double(f, v))
      throw InputError("--imu-status \"" + text + "\": " + what + " \"" + std::string(f) +
                       "\" is not a number" + fix);
    return v;
  };
  const std::string_view t(text);
  const double bits = number(t.substr(0, at), "BITS");
  PublisherOptions::StatusWindow w;
  w.from_s = number(t.substr(at + 1, colon - at - 1), "FROM");
  w.to_s = number(t.substr(colon + 1), "TO");
  if (!(bits >= 1 && bits <= 255 && bits == std::floor(bits)))
    throw InputError("--imu-status \"" + text + "\": BITS must be an integer in 1..255" + fix);
  if (!(w.from_s >= 0 && w.from_s < w.to_s))
    throw InputError("--imu-status \"" + text + "\": needs 0 <= FROM < TO (s)" + fix);
  w.bits = static_cast<unsigned>(bits);
  return w;
}

int run_serve(const ServeArgs& a) {
  // Handlers first: a SIGTERM during start-up is a clean stop too.
  g_stop = 0;
  g_estop = 0;
  g_interlock_open = 0;
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  std::signal(SIGUSR1, on_usr1);
  std::signal(SIGUSR2, on_usr2);
  const auto order = proto::parse_word_order(a.word_order);
  if (!order)
    throw InputError("--word-order \"" + a.word_order + "\": use high-first or low-first");
  if (!(a.time_scale >= 0) || !std::isfinite(a.time_scale))
    throw InputError("--time-scale must be >= 0 (1 = real time, 0 = as fast as possible)");
  if (!(a.duration_s >= 0)) throw InputError("--duration-s must be >= 0 (0 = until SIGTERM)");
  if (!(a.imu_latency_s >= 0 && a.imu_latency_s <= 60))
    throw InputError("--imu-latency-s must be in [0, 60] simulated seconds");
  if (a.imu_latency_s > 0 && a.time_scale == 0)
    throw InputError("--imu-latency-s needs a paced clock: give --time-scale > 0");
  std::vector<PublisherOptions::StatusWindow> status_windows;
  for (const auto& w : a.imu_status) status_windows.push_back(parse_imu_status(w));
  Scenario s = load_scenario(a.scenario);
  if (a.imu_rate_hz) s.imu_rate_hz = *a.imu_rate_hz;
  if (a.latitude_deg) s.site.latitude_rad = *a.latitude_deg * kDeg;
  validate(s, "scenario " + a.scenario + " with the command-line options");
  drivers::check_turntable_spec(a.turntable);  // before anything is written or bound
  if (!a.truth_out.empty()) write_calibration(a.truth_out, truth_calibration(s));

  // The emulated rig, at rest at zero angles at simulated time 0.
  SimTable table(turntable_config(s), serve_sub_seed(a.seed, 1));
  std::mutex table_mutex;
  // One simulated clock for the table and the IMU. Unpaced (0), the IMU
  // stream drives it: the table answers at the time of the latest sample.
  Pacer pacer(a.time_scale);
  pacer.start(0.0);
  const bool paced = pacer.time_scale() > 0;
  auto sim_now = [&pacer, &table, paced] { return paced ? pacer.sim_now() : table.now_s(); };

  auto bus = open_can_server(a.imu);
  // The turntable of the protocol the transport string names (the Modbus
  // slave, CiA 402 drives on a CAN bus, ...).
  auto turntable = open_emulated_turntable(
      a.turntable, {table, table_mutex, sim_now, a.imu, *bus, *order, a.turntable_faults});
  turntable->start();
  PublisherOptions po;
  po.rate_hz = s.imu_rate_hz;
  if (!a.imu_dbc.empty() || !a.imu_map.empty()) {
    po.layout = proto::imu::load_imu_decoder({a.imu_dbc, a.imu_map}).layout();
    if (po.layout->rate_hz > 0 && std::abs(po.layout->rate_hz - po.rate_hz) > 1e-9)
      throw InputError(a.imu_map + ": rate_hz = " + std::to_string(po.layout->rate_hz) +
                       " but the IMU runs at " + std::to_string(po.rate_hz) +
                       " Hz; give --imu-rate " + std::to_string(po.layout->rate_hz));
    proto::imu::DbcImuEncoder check(po.layout);  // refuses what it cannot send
    if (po.layout->needs_fd() && !bus->carries_fd())
      throw InputError(a.imu_dbc + ": the IMU map " + a.imu_map + " sends CAN FD frames, but " +
                       a.imu + " carries classic CAN only (ip link set IFACE mtu 72)");
  }
  po.time_scale = a.time_scale;
  po.latency_s = a.imu_latency_s;
  po.status_windows = status_windows;
  po.pacer = &pacer;
  po.temperature_warmup_c = 2.0;  // 25 degC at power-on, 27 degC warm (sim/README.md)
  if (a.duration_s > 0)
    po.max_samples = static_cast<uint64_t>(std::ceil(a.duration_s * po.rate_hz));
  ImuPublisher pub(*bus, emulated_imu_on(table, table_mutex, s, serve_sub_seed(a.seed, 2)), po);
  std::unique_ptr<GpioServer> gpio;
  if (!a.gpio.empty()) {
    gpio = std::make_unique<GpioServer>(a.gpio, sim_now);
    gpio->start();
    std::fprintf(stderr, "rigsim serve: GPIO lines (rig-gpio/1) on %s, port %u\n", a.gpio.c_str(),
                 static_cast<unsigned>(gpio->port()));
  }
  const auto wall0 = std::chrono::steady_clock::now();
  pub.start();
  std::fprintf(stderr,
               "rigsim serve: scenario %s, seed %llu: turntable on %s, IMU %.0f Hz on %s, "
               "time scale %g\n",
               s.name.c_str(), static_cast<unsigned long long>(a.seed), a.turntable.c_str(),
               s.imu_rate_hz, a.imu.c_str(), a.time_scale);
  bool estop = false, interlock_open = false;
  auto write_status = [&] {
    if (a.status_out.empty()) return;
    std::lock_guard lk(table_mutex);
    write_serve_status(a.status_out, table);
  };
  auto status_at = std::chrono::steady_clock::now();
  while (!g_stop && !pub.done()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    turntable->poll(sim_now());
    if (const auto now = std::chrono::steady_clock::now(); now - status_at >= kStatusEvery) {
      status_at = now;
      write_status();
    }
    // The table's own inputs, for safety tests: SIGUSR1 asserts the e-stop,
    // SIGUSR2 opens the door interlock (both latch until restart). With
    // --gpio the same button drives the GPIO line too, as one wired to both.
    if (g_estop && !estop) {
      estop = true;
      if (gpio) gpio->set({.estop = true, .interlock = {}, .ready = {}}, "SIGUSR1");
      std::lock_guard lk(table_mutex);
      table.set_estop(true);
      std::fprintf(stderr, "rigsim serve: e-stop asserted (SIGUSR1)\n");
    }
    if (g_interlock_open && !interlock_open) {
      interlock_open = true;
      if (gpio) gpio->set({.estop = {}, .interlock = false, .ready = {}}, "SIGUSR2");
      std::lock_guard lk(table_mutex);
      table.set_interlock(false);
      std::fprintf(stderr, "rigsim serve: interlock opened (SIGUSR2)\n");
    }
  }
  pub.stop();
  if (gpio) gpio->stop();
  turntable->stop();
  write_status();
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  std::fprintf(stderr,
               "rigsim serve: stopped at %.3f s simulated after %.3f s wall (%.1fx): %llu IMU "
               "samples (%.0f/s, max lag %.1f ms), %s\n",
               pub.sim_time_s(), wall, wall > 0 ? pub.sim_time_s() / wall : 0.0,
               static_cast<unsigned long long>(pub.samples_sent()),
               wall > 0 ? static_cast<double>(pub.samples_sent()) / wall : 0.0,
               pub.max_lag_s() * 1e3, turntable->summary().c_str());
  return kExitOk;
}
}  // namespace

ServeCommand add_serve_command(CLI::App& app) {
  auto args = std::make_shared<ServeArgs>();
  auto* sub = app.add_subcommand(
      "serve",
      "Run the emulated rig on the real wires: the turntable answers the Modbus register map "
      "(proto/modbus-turntable.md), the IMU streams rig-imu-can/1 frames (proto/imu-can.md) at "
      "its rate in simulated time. Runs until SIGTERM/SIGINT (exit 0) or --duration-s; SIGUSR1 "
      "asserts the table's e-stop, SIGUSR2 opens its interlock (and the --gpio lines with them).");
  sub->add_option("--scenario", args->scenario,
                  "\"paper\" (built-in) or a scenario TOML file: site, turntable limits and "
                  "stop errors, IMU rate, true errors and noise")
      ->capture_default_str();
  sub->add_option("--seed", args->seed, "random seed (table stop errors, IMU noise)")
      ->capture_default_str();
  sub->add_option("--turntable,--modbus", args->turntable,
                  "turntable transport: modbus-tcp:HOST:PORT (listen), "
                  "modbus-rtu:DEVICE:BAUD:8N1 (e.g. one end of a pty pair) or "
                  "canopen:<CAN transport>:outer=N,middle=N,inner=N (three CiA 402 drives, "
                  "proto/canopen-turntable.md; the same bus as --imu is shared), "
                  "scpi-tcp:HOST:PORT or scpi-serial:DEVICE:BAUD (the SCPI command tree, "
                  "proto/scpi-turntable.md)")
      ->capture_default_str();
  sub->add_option("--imu", args->imu,
                  "IMU transport: socketcand:HOST:PORT:BUS (a socketcand server), "
                  "socketcan:IFACE or virtual:NAME")
      ->capture_default_str();
  sub->add_option("--imu-dbc", args->imu_dbc,
                  "send the IMU in another layout: its DBC file (with --imu-map; "
                  "proto/imu-can.md, rig-imu-map/1)");
  sub->add_option("--imu-map", args->imu_map,
                  "the IMU map (TOML) naming the DBC signals of each quantity (with --imu-dbc)");
  sub->add_option("--time-scale", args->time_scale,
                  "simulated seconds per wall second: 1 real time, N faster, 0 as fast as "
                  "possible (the IMU stream drives the clock)")
      ->capture_default_str();
  sub->add_option("--imu-latency-s", args->imu_latency_s,
                  "send each IMU sample this much simulated time after the instant it measures "
                  "(an IMU whose data arrive late against the turntable's answers; paced only)")
      ->capture_default_str();
  sub->add_option("--imu-status", args->imu_status,
                  "BITS@FROM:TO: the IMU sets these status bits (proto/imu-can.md: 1 gyro fault, "
                  "2 accelerometer fault, 64 warm-up, ...) on its samples in (FROM, TO] "
                  "simulated seconds (repeatable)");
  sub->add_option("--imu-rate,--imu-rate-hz", args->imu_rate_hz,
                  "IMU sample rate (Hz, 50..2000), overriding the scenario's");
  sub->add_option("--latitude,--latitude-deg", args->latitude_deg,
                  "site latitude (deg), overriding the scenario's")
      ->check(CLI::Range(-90.0, 90.0));
  sub->add_option("--word-order", args->word_order,
                  "Modbus 32-bit word order: high-first|low-first")
      ->capture_default_str();
  sub->add_option("--truth-out", args->truth_out,
                  "write the scenario's true IMU errors here (rig-calibration/1, method "
                  "\"truth\") before serving");
  sub->add_option("--duration-s,--duration", args->duration_s,
                  "stop after this much simulated time (s); 0 = until SIGTERM/SIGINT")
      ->capture_default_str();
  sub->add_option("--gpio", args->gpio,
                  "serve the rig's GPIO lines (e-stop, interlock, ready) on HOST:PORT, protocol "
                  "rig-gpio/1 (proto/gpio-tcp.md); rigd reads them with gpio = \"sim:HOST:PORT\", "
                  "`rigsim gpio HOST:PORT --estop on` drives them");
  sub->add_option("--status-out", args->status_out,
                  "rewrite FILE every 20 ms (wall) with the table as the emulator sees it: each "
                  "axis's mode, angle, rate, motion and fault code, and the stops commanded so "
                  "far (JSON, rigsim-serve-status/1; for tests)");
  sub->add_option("--turntable-fault,--canopen-fault", args->turntable_faults,
                  "inject a turntable fault at a simulated time (repeatable). canopen: "
                  "silence:AXIS@T (power lost) or emcy:AXIS:CODE@T; scpi-: estop@T, "
                  "interlock-open@T, silence:AXIS@T, mute@T, garbage@T, error:CODE@T, "
                  "idn:MODEL@T");
  return {sub, [args] { return run_serve(*args); }};
}

}  // namespace rig::sim::serve
