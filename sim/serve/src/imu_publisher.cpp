#include "rig/sim/serve/imu_publisher.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <vector>

#include "rig/proto/imu_can.h"
#include "rig/proto/imu_dbc_encoder.h"

namespace rig::sim::serve {

namespace imu = proto::imu;

double emulated_temperature_c(const PublisherOptions& opt, double t_s) {
  return opt.temperature_c +
         opt.temperature_warmup_c * -std::expm1(-t_s / opt.temperature_warmup_s);
}

ImuPublisher::ImuPublisher(drivers::CanTransport& bus, ImuProducer producer, PublisherOptions opt)
    : bus_(bus), producer_(std::move(producer)), opt_(opt) {}
ImuPublisher::~ImuPublisher() {
  stop();
}

void ImuPublisher::start() {
  thread_ = std::thread([this] { run(); });
}
void ImuPublisher::stop() {
  stopping_ = true;
  if (thread_.joinable()) thread_.join();
  done_ = true;
}

void ImuPublisher::run() {
  using clock = Pacer::Clock;
  Pacer own(opt_.time_scale);
  own.start(opt_.t0_s);
  const Pacer& pacer = opt_.pacer ? *opt_.pacer : own;
  const bool paced = pacer.time_scale() > 0;
  const uint64_t health_every = std::max<uint64_t>(1, static_cast<uint64_t>(opt_.rate_hz / 10));
  imu::Quantizer q;
  std::optional<imu::DbcImuEncoder> encoder;
  if (opt_.layout) encoder.emplace(opt_.layout);
  std::vector<proto::CanFrame> batch;
  batch.reserve(1024);
  uint8_t latched = 0;
  double max_lag = 0;
  for (uint64_t k = 1; !stopping_; ++k) {
    // Sensor time k / rate: exact for the rates in use, no accumulated error.
    const double t = opt_.t0_s + static_cast<double>(k) / opt_.rate_hz;
    if (paced) {
      const auto due = pacer.due(t + opt_.latency_s);
      const auto now = clock::now();
      if (due > now) {
        if (!batch.empty()) {
          bus_.send(batch);
          batch.clear();
        }
        std::this_thread::sleep_until(due);
      } else if (k > 100) {
        max_lag = std::max(max_lag, std::chrono::duration<double>(now - due).count());
        max_lag_ = max_lag;
      }
    }
    ImuIncrement inc = producer_(t);
    for (const auto& w : opt_.status_windows)
      if (inc.t_s > w.from_s && inc.t_s <= w.to_s) inc.status |= static_cast<uint8_t>(w.bits);
    if (encoder) {
      imu::DbcSampleIn in;
      in.t_s = inc.t_s;
      in.dt_s = 1.0 / opt_.rate_hz;
      in.dtheta_rad = inc.dtheta_rad;
      in.dv_mps = inc.dv_mps;
      in.index = k;
      in.status = inc.status;
      in.temperature_c = emulated_temperature_c(opt_, t);
      for (const auto& f : encoder->encode(in)) batch.push_back(f);
    } else {
      imu::WireSample w;
      w.status = inc.status;
      q.quantize(inc.dtheta_rad.data(), inc.dv_mps.data(), w);
      w.counter = static_cast<uint16_t>(k);
      w.time_us = static_cast<uint32_t>(static_cast<uint64_t>(std::llround(inc.t_s * 1e6)));
      latched |= w.status;
      for (const auto& f : imu::encode_sample(w, opt_.base_id)) batch.push_back(f);
      if (k % health_every == 0) {
        batch.push_back(imu::encode_health(
            {w.counter,
             static_cast<int16_t>(
                 std::lround(emulated_temperature_c(opt_, t) / imu::kTemperatureLsbC)),
             static_cast<uint16_t>(std::lround(opt_.rate_hz)), latched},
            opt_.base_id));
        latched = 0;
      }
    }
    if (batch.size() >= 1000) {
      bus_.send(batch);
      batch.clear();
    }
    sent_ = k;
    t_ = t;
    if (opt_.max_samples && k >= opt_.max_samples) break;
  }
  if (!batch.empty()) bus_.send(batch);
  done_ = true;
}

}  // namespace rig::sim::serve
