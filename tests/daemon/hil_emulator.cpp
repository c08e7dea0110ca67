// The emulated rig for the daemon's hardware-in-loop tests: the
// rig::sim::serve pieces of `rigsim serve` (Modbus slave over the stand-in
// table, IMU publisher over a socketcand server) with a known IMU error set
// and white noise applied through rig::sim::ImuModel, so the calibration
// has a truth to match. SIGUSR1 asserts the table's e-stop input (the test's
// e-stop line); SIGUSR2 opens the interlock. Stops on SIGTERM or --duration.
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <mutex>
#include <thread>

#include "rig/calib/cli_util.h"
#include "rig/calib/units.h"
#include "rig/sim/imu_model.h"
#include "rig/sim/serve/can_server.h"
#include "rig/sim/serve/modbus_slave.h"
#include "rig/sim/serve/serve.h"

namespace {
volatile std::sig_atomic_t g_stop = 0, g_estop = 0, g_interlock_open = 0;

rig::ImuErrors test_errors() {
  using namespace rig;
  ImuErrors e;
  // Paper-sized errors (Table 2 magnitudes).
  e.k[dKax] = 200 * kPpm;
  e.k[dKay] = -150 * kPpm;
  e.k[dKaz] = 100 * kPpm;
  e.k[Mayx] = 20 * kArcsec;
  e.k[Mazx] = -30 * kArcsec;
  e.k[Mazy] = 25 * kArcsec;
  e.k[Bax] = 100 * kMicroG;
  e.k[Bay] = -80 * kMicroG;
  e.k[Baz] = 60 * kMicroG;
  e.k[dKgx] = 30 * kPpm;
  e.k[dKgy] = -20 * kPpm;
  e.k[dKgz] = 25 * kPpm;
  e.k[Mgxy] = 10 * kArcsec;
  e.k[Mgxz] = -15 * kArcsec;
  e.k[Mgyx] = 12 * kArcsec;
  e.k[Mgyz] = -8 * kArcsec;
  e.k[Mgzx] = 9 * kArcsec;
  e.k[Mgzy] = -11 * kArcsec;
  e.k[Bgx] = 0.05 * kDegPerHour;
  e.k[Bgy] = -0.04 * kDegPerHour;
  e.k[Bgz] = 0.03 * kDegPerHour;
  return e;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace rig;
  using namespace rig::sim::serve;
  CLI::App app{"rig_hil_emulator: emulated rig with a known IMU error set", "rig_hil_emulator"};
  std::string modbus = "modbus-tcp:127.0.0.1:1502", imu = "socketcand:127.0.0.1:29536:can0",
              truth_out;
  double time_scale = 100, rate_hz = 100, latitude_deg = 45, duration_s = 0, noise = 1.0;
  bool zero_errors = false;
  uint64_t seed = 7;
  app.add_option("--modbus", modbus);
  app.add_option("--imu", imu);
  app.add_option("--time-scale", time_scale);
  app.add_option("--imu-rate", rate_hz);
  app.add_option("--latitude", latitude_deg);
  app.add_option("--truth-out", truth_out);
  app.add_option("--duration", duration_s, "wall seconds, 0 = until SIGTERM");
  app.add_option("--noise", noise, "noise scale (1 = 10 ug, 0.01 deg/h over 1 s)");
  app.add_option("--seed", seed);
  app.add_flag("--zero-errors", zero_errors);
  return run_tool(app, argc, argv, [&] {
    const auto tt_spec = drivers::parse_turntable_spec(modbus);
    auto bus = open_can_server(imu);
    SimpleTable table;
    std::mutex table_mutex;
    const auto wall0 = std::chrono::steady_clock::now();
    // The table runs on the IMU's clock (the time of the newest sample
    // produced), so the IMU never sees a table that ran ahead of its sample.
    std::atomic<double> imu_clock{0.0};
    auto sim_now = [&] { return imu_clock.load(); };
    ModbusSlave slave(table, table_mutex, sim_now, tt_spec, {});
    slave.start();
    const ImuErrors errors = zero_errors ? ImuErrors{} : test_errors();
    sim::ImuNoise nz;
    nz.gyro_sigma_1s_radps = noise * 0.01 * kDegPerHour;
    nz.accel_sigma_1s_mps2 = noise * 10 * kMicroG;
    auto model = std::make_shared<sim::ImuModel>(errors, nz, seed);
    auto perfect = perfect_imu_on(table, table_mutex, latitude_deg * kDeg, rate_hz);
    const double dt = 1.0 / rate_hz;
    ImuProducer producer = [perfect, model, dt, &imu_clock](double t_s) {
      ImuIncrement inc = perfect(t_s);
      imu_clock.store(t_s);
      Vec3 th(inc.dtheta_rad[0], inc.dtheta_rad[1], inc.dtheta_rad[2]);
      Vec3 dv(inc.dv_mps[0], inc.dv_mps[1], inc.dv_mps[2]);
      model->measure(dt, th, dv);
      for (int i = 0; i < 3; ++i) {
        inc.dtheta_rad[i] = th[i];
        inc.dv_mps[i] = dv[i];
      }
      return inc;
    };
    PublisherOptions po;
    po.rate_hz = rate_hz;
    po.time_scale = time_scale;
    ImuPublisher pub(*bus, producer, po);
    pub.start();
    if (!truth_out.empty()) {
      Calibration truth;
      truth.method = "truth";
      truth.parameters = errors;
      write_calibration(truth_out, truth);
    }
    std::signal(SIGTERM, [](int) { g_stop = 1; });
    std::signal(SIGINT, [](int) { g_stop = 1; });
    std::signal(SIGUSR1, [](int) { g_estop = 1; });
    std::signal(SIGUSR2, [](int) { g_interlock_open = 1; });
    std::fprintf(stderr, "rig_hil_emulator: %s, IMU %.0f Hz on %s, time scale %g\n", modbus.c_str(),
                 rate_hz, imu.c_str(), time_scale);
    bool estop = false, interlock_open = false;
    while (!g_stop) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      if (g_estop && !estop) {
        estop = true;
        std::lock_guard lk(table_mutex);
        table.set_estop(true);
        std::fprintf(stderr, "rig_hil_emulator: e-stop asserted\n");
      }
      if (g_interlock_open && !interlock_open) {
        interlock_open = true;
        std::lock_guard lk(table_mutex);
        table.set_interlock(false);
      }
      if (duration_s > 0 &&
          std::chrono::steady_clock::now() - wall0 > std::chrono::duration<double>(duration_s))
        break;
    }
    pub.stop();
    slave.stop();
    return kExitOk;
  });
}
