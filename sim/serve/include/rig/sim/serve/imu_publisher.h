// Streams an emulated IMU onto a CAN transport as rig-imu-can/1 frames at
// its sample rate in simulated time, paced against the wall clock
// (rig::sim::Pacer: its own, or one shared with the turntable's clock).
#pragma once

#include <array>
#include <atomic>
#include <functional>
#include <memory>
#include <thread>
#include <vector>

#include "rig/drivers/can_transport.h"
#include "rig/proto/imu_dbc.h"
#include "rig/sim/pacer.h"

namespace rig::sim::serve {

/// One IMU sample in SI (what an IMU producer hands the publisher).
struct ImuIncrement {
  double t_s = 0;                      ///< end of the interval, IMU time (s)
  std::array<double, 3> dtheta_rad{};  ///< body angle increment (rad)
  std::array<double, 3> dv_mps{};      ///< body velocity increment (m/s)
  uint8_t status = 0;                  ///< proto::imu::StatusBit set
};

/// Produces the sample ending at t_s (s). Called from the publisher thread.
using ImuProducer = std::function<ImuIncrement(double t_s)>;

struct PublisherOptions {
  double rate_hz = 200.0;   ///< IMU sample rate (Hz)
  double time_scale = 1.0;  ///< simulated s per wall s; 0 = as fast as possible
  uint32_t base_id = 0x100;
  /// Health frames' temperature: temperature_c at t = 0, warming up by
  /// warmup_c with time constant warmup_s (simulated time):
  /// T(t) = temperature_c + warmup_c (1 - exp(-t / warmup_s)).
  double temperature_c = 25.0;
  double temperature_warmup_c = 0.0;     ///< degC; 0 = constant
  double temperature_warmup_s = 1800.0;  ///< s, > 0
  double t0_s = 0.0;                     ///< simulated time of the first interval's start (s)
  /// Each sample leaves this much simulated time after the instant it
  /// measures (paced only): an IMU whose data reach the bus late against
  /// the turntable's answers (s, >= 0).
  double latency_s = 0.0;
  /// Status bits (proto::imu::StatusBit) the IMU sets on every sample
  /// whose t_s lies in (from_s, to_s]: a fault, warm-up, ... on demand.
  struct StatusWindow {
    unsigned bits = 0;
    double from_s = 0, to_s = 0;
  };
  std::vector<StatusWindow> status_windows;
  uint64_t max_samples = 0;  ///< stop after this many (0 = until stop())
  /// Shared simulated clock (already started); null: the publisher paces
  /// itself with Pacer(time_scale) anchored at t0_s when its thread starts.
  const Pacer* pacer = nullptr;
  /// Send in this IMU map's layout (rig-imu-map/1; CAN FD frames for its
  /// FD messages) instead of rig-imu-can/1; null = rig-imu-can/1.
  std::shared_ptr<const proto::imu::DbcImuLayout> layout;
};

/// The temperature the publisher reports at simulated time t_s (degC).
double emulated_temperature_c(const PublisherOptions& opt, double t_s);

class ImuPublisher {
 public:
  ImuPublisher(drivers::CanTransport& bus, ImuProducer producer, PublisherOptions opt);
  ~ImuPublisher();
  void start();
  void stop();
  /// True once max_samples are sent (or after stop()).
  bool done() const { return done_.load(); }
  uint64_t samples_sent() const { return sent_.load(); }
  /// Simulated time of the last sample sent (s).
  double sim_time_s() const { return t_.load(); }
  /// Largest wall-clock lateness of a sample behind its due time (s),
  /// ignoring the first 100 samples (start-up); 0 when unpaced.
  double max_lag_s() const { return max_lag_.load(); }

 private:
  void run();
  drivers::CanTransport& bus_;
  ImuProducer producer_;
  PublisherOptions opt_;
  std::thread thread_;
  std::atomic<bool> stopping_{false}, done_{false};
  std::atomic<uint64_t> sent_{0};
  std::atomic<double> t_{0};
  std::atomic<double> max_lag_{0};
};

}  // namespace rig::sim::serve
