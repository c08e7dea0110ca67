#include <chrono>
#include <csignal>
#include <cstdio>
#include <thread>

#include "rig/calib/cli_util.h"
#include "rig/calib/rotation.h"
#include "rig/calib/run_format.h"
#include "rig/calib/units.h"
#include "rig/sim/serve/can_server.h"
#include "rig/sim/serve/modbus_slave.h"
#include "rig/sim/serve/serve.h"

namespace rig::sim::serve {

namespace {
volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

struct ServeArgs {
  std::string scenario = "paper";
  uint64_t seed = 1;
  std::string modbus = "modbus-tcp:127.0.0.1:1502";
  std::string imu = "socketcand:127.0.0.1:29536:can0";
  double time_scale = 1.0;
  double imu_rate_hz = 200.0;
  double latitude_deg = 45.0;
  std::string word_order = "high-first";
  std::string truth_out;
  double duration_s = 0.0;
};

int run_serve(const ServeArgs& a) {
  const auto order = proto::parse_word_order(a.word_order);
  if (!order)
    throw InputError("--word-order \"" + a.word_order + "\": use high-first or low-first");
  if (a.scenario != "paper")
    throw InputError("--scenario \"" + a.scenario + "\": only \"paper\" is served for now");
  if (!(a.imu_rate_hz > 0 && a.imu_rate_hz <= 10000))
    throw InputError("--imu-rate must be in (0, 10000] Hz");
  const auto tt_spec = drivers::parse_turntable_spec(a.modbus);
  auto bus = open_can_server(a.imu);

  SimpleTable table;
  std::mutex table_mutex;
  const auto wall0 = std::chrono::steady_clock::now();
  auto sim_now = [&]() {
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    return a.time_scale > 0 ? wall * a.time_scale : wall;
  };
  ModbusSlave slave(table, table_mutex, sim_now, tt_spec, {*order, 1});
  slave.start();
  PublisherOptions po;
  po.rate_hz = a.imu_rate_hz;
  po.time_scale = a.time_scale;
  ImuPublisher pub(*bus, perfect_imu_on(table, table_mutex, a.latitude_deg * kDeg, a.imu_rate_hz),
                   po);
  pub.start();
  if (!a.truth_out.empty()) {
    Calibration truth;
    truth.method = "truth";
    write_calibration(a.truth_out, truth);
  }
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  std::fprintf(stderr, "rigsim serve: turntable on %s, IMU %.0f Hz on %s, time scale %g\n",
               a.modbus.c_str(), a.imu_rate_hz, a.imu.c_str(), a.time_scale);
  while (!g_stop) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (a.duration_s > 0 && pub.sim_time_s() >= a.duration_s) break;
  }
  pub.stop();
  slave.stop();
  std::fprintf(stderr, "rigsim serve: stopped after %llu IMU samples, %llu Modbus requests\n",
               static_cast<unsigned long long>(pub.samples_sent()),
               static_cast<unsigned long long>(slave.requests()));
  return kExitOk;
}
}  // namespace

ImuProducer perfect_imu_on(TableBackend& table, std::mutex& m, double latitude_rad,
                           double rate_hz) {
  struct State {
    bool first = true;
    Mat3 C_prev = Mat3::Identity();
  };
  auto st = std::make_shared<State>();
  const Vec3 w_ie_n(0.0, kEarthRateWgs84 * std::cos(latitude_rad),
                    kEarthRateWgs84 * std::sin(latitude_rad));
  const Vec3 f_n(0.0, 0.0, kStandardGravity);
  const double dt = 1.0 / rate_hz;
  return [&table, &m, st, w_ie_n, f_n, dt](double t_s) {
    std::array<double, 3> ang;
    {
      std::lock_guard lk(m);
      if (t_s > table.now_s()) table.advance_to(t_s);
      ang = table.true_angles_rad();
    }
    const Mat3 C = table_C_bn(Geometry::horizontal, 0.0, ang[0], ang[1], ang[2]);
    if (st->first) {
      st->C_prev = C;
      st->first = false;
    }
    // Table rotation over the interval (body), plus Earth rate seen in body.
    const Vec3 dth = rotvec_from_dcm(st->C_prev.transpose() * C) + C.transpose() * w_ie_n * dt;
    const Mat3 C_mid =
        quat_from_rotvec(0.5 * rotvec_from_dcm(st->C_prev.transpose() * C)).toRotationMatrix();
    const Vec3 dv = (st->C_prev * C_mid).transpose() * f_n * dt;
    st->C_prev = C;
    ImuIncrement inc;
    inc.t_s = t_s;
    for (int i = 0; i < 3; ++i) {
      inc.dtheta_rad[i] = dth[i];
      inc.dv_mps[i] = dv[i];
    }
    return inc;
  };
}

ServeCommand add_serve_command(CLI::App& app) {
  auto args = std::make_shared<ServeArgs>();
  auto* sub =
      app.add_subcommand("serve", "emulated rig on the wires: Modbus turntable, IMU on CAN");
  sub->add_option("--scenario", args->scenario, "scenario name")->capture_default_str();
  sub->add_option("--seed", args->seed, "random seed")->capture_default_str();
  sub->add_option("--modbus", args->modbus, "modbus-tcp:HOST:PORT or modbus-rtu:DEVICE:BAUD:8N1")
      ->capture_default_str();
  sub->add_option("--imu", args->imu, "socketcand:HOST:PORT:BUS, socketcan:IFACE or virtual:NAME")
      ->capture_default_str();
  sub->add_option("--time-scale", args->time_scale, "simulated seconds per wall second")
      ->capture_default_str();
  sub->add_option("--imu-rate", args->imu_rate_hz, "IMU sample rate (Hz)")->capture_default_str();
  sub->add_option("--latitude", args->latitude_deg, "site latitude (deg)")->capture_default_str();
  sub->add_option("--word-order", args->word_order,
                  "Modbus 32-bit word order: high-first|low-first")
      ->capture_default_str();
  sub->add_option("--truth-out", args->truth_out, "write the true IMU errors (rig-calibration/1)");
  sub->add_option("--duration", args->duration_s,
                  "stop after this much simulated time (s); 0 = SIGTERM");
  return {sub, [args] { return run_serve(*args); }};
}

}  // namespace rig::sim::serve
