// The run sequence and the sinks; see record.h and sim/README.md.
#include "rig/sim/record.h"

#include <cmath>

#include "rig/sim/imu_model.h"
#include "rig/sim/kinematics.h"
#include "rig/sim/turntable.h"

namespace rig::sim {

void FileRunSink::on_info(const RunInfo& info) {
  writer_ = std::make_unique<RunWriter>(dir_, info, info.gravity_given, info.earth_rate_given);
}

namespace {

/// splitmix64: independent sub-seeds for the turntable and the IMU streams.
uint64_t sub_seed(uint64_t seed, uint64_t stream) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

double wrap_pi(double a) {
  return a - 2.0 * kPi * std::round(a / (2.0 * kPi));
}

const char* const kAxisNames[kNumAxes] = {"outer", "middle", "inner"};

/// Drives the turntable and produces the samples between events.
class Recorder {
 public:
  Recorder(const Scenario& s, uint64_t seed, RunSink& sink)
      : s_(s),
        plan_(timed_plan(s.plan, s.timing)),
        sink_(sink),
        table_(turntable_config(s), sub_seed(seed, 1)),
        imu_(s.true_errors(), s.noise, sub_seed(seed, 2)),
        errors_(s.true_errors()),
        extended_(s.has_extended()),
        integrator_(s.resolved_site(), s.geometry, s.base_azimuth_rad),
        rate_hz_(s.imu_rate_hz),
        dt_(1.0 / s.imu_rate_hz) {}

  SimSummary run() {
    sink_.on_info(run_info(s_));
    int step = 0, pos_index = 0;
    for (const TimedPosition& pos : plan_.positions) {
      ++pos_index;
      advance(end_s_);  // the previous position's last dwell is over
      // Move the axes given to the position (slip-ring axes the short way).
      for (int a = 0; a < kNumAxes; ++a) {
        if (!pos.angle_rad[a]) continue;
        const double cur = table_.target(a);
        const double target =
            s_.axes[a].soft_limited ? *pos.angle_rad[a] : cur + wrap_pi(*pos.angle_rad[a] - cur);
        check(table_.command_position(a, target), pos_index, 0, a);
      }
      double t_ready = all_in_position();
      advance(t_ready);
      if (pos.static_s > 0) {
        sink_.on_static(StaticWindow{t_ready, t_ready + pos.static_s});
        t_ready += pos.static_s;
      }
      end_s_ = t_ready;
      if (pos.rotations.empty()) continue;
      double align_start = t_ready;
      double t_cmd = t_ready + pos.align_s;
      int rot_index = 0;
      for (const TimedRotation& r : pos.rotations) {
        ++rot_index;
        advance(t_cmd);
        check(table_.command_position(r.axis, table_.target(r.axis) + r.angle_rad, r.rate_radps,
                                      r.accel_radps2),
              pos_index, rot_index, r.axis);
        const double rotate_end = all_in_position();
        const double dwell_end = rotate_end + r.dwell_s;
        sink_.on_step(StepWindow{++step, align_start, t_cmd, rotate_end, dwell_end});
        align_start = rotate_end;
        t_cmd = dwell_end;
      }
      end_s_ = t_cmd;
    }
    advance(end_s_);
    if (static_cast<double>(k_) / rate_hz_ < end_s_) emit_sample();  // cover the last dwell
    sink_.on_end();
    SimSummary sum;
    sum.imu_samples = k_;
    sum.table_rows = j_;
    sum.steps = step;
    sum.duration_s = static_cast<double>(k_) / rate_hz_;
    return sum;
  }

 private:
  void check(CommandStatus st, int pos, int rot, int axis) {
    if (st == CommandStatus::ok) return;
    const std::string what =
        rot == 0 ? "the move to position " + std::to_string(pos)
                 : "rotation " + std::to_string(rot) + " of position " + std::to_string(pos);
    throw InputError(
        "plan: the turntable rejected " + what + " on the " + kAxisNames[axis] + " axis (" +
        (st == CommandStatus::rejected_limit ? "outside its soft limits" : "bad value or fault") +
        "); change the plan or the turntable limits");
  }
  double all_in_position() const {
    double t = table_.now();
    for (int a = 0; a < kNumAxes; ++a) t = std::max(t, table_.in_position_time(a));
    if (!std::isfinite(t))
      throw InputError("plan: an axis never reaches its position; check the plan");
    return t;
  }
  /// Emits every sample ending at or before t, then moves the table clock to t.
  void advance(double t) {
    while (static_cast<double>(k_ + 1) / rate_hz_ <= t) emit_sample();
    table_.advance_to(t);
  }
  void emit_sample() {
    const double t0 = static_cast<double>(k_) / rate_hz_;
    const double t1 = static_cast<double>(k_ + 1) / rate_hz_;
    while (true) {  // table rows due by the end of this interval
      const double tj = static_cast<double>(j_) / s_.table_report_rate_hz;
      if (tj > t1) break;
      sink_.on_table(tj, table_.reported_angles(tj));
      ++j_;
    }
    ImuSample smp;
    smp.t_s = t1;
    if (extended_) {
      Vec3 dv_ref, f2;
      Mat3 dv_acc;
      integrator_.integrate_extended(table_, t0, t1, dt_, errors_, smp.dtheta_b, dv_ref, dv_acc,
                                     f2);
      imu_.measure_extended(dt_, smp.dtheta_b, dv_ref, dv_acc, f2, smp.dv_b);
    } else {
      integrator_.integrate(table_, t0, t1, dt_, smp.dtheta_b, smp.dv_b);
      imu_.measure(dt_, smp.dtheta_b, smp.dv_b);
    }
    sink_.on_imu(smp);
    ++k_;
    // The next accelerometer interval starts tGA before t1.
    table_.prune_before(t1 - errors_.tGA_s());
  }

  const Scenario& s_;
  const TimedPlan plan_;
  RunSink& sink_;
  Turntable table_;
  ImuModel imu_;
  ExtendedErrors errors_;  ///< the true errors, all terms
  bool extended_;          ///< some term beyond the core is non-zero
  IncrementIntegrator integrator_;
  double rate_hz_, dt_;
  int64_t k_ = 0;  ///< IMU samples emitted; sample k ends at k / rate
  int64_t j_ = 0;  ///< table rows emitted; row j at j / report rate
  double end_s_ = 0.0;
};

}  // namespace

SimSummary simulate(const Scenario& s, uint64_t seed, RunSink& sink) {
  validate(s, "scenario \"" + s.name + "\"");
  Recorder r(s, seed, sink);
  return r.run();
}

int64_t expected_imu_samples(const Scenario& s) {
  // Dry run of the timing on a noiseless table.
  Scenario q = s;
  q.stop_error_sigma_rad = 0.0;
  TurntableConfig cfg = turntable_config(q);
  Turntable t(cfg, 0);
  double end = 0.0;
  for (const TimedPosition& pos : timed_plan(q.plan, q.timing).positions) {
    for (int a = 0; a < kNumAxes; ++a)
      if (pos.angle_rad[a]) {
        const double cur = t.target(a);
        t.command_position(
            a, q.axes[a].soft_limited ? *pos.angle_rad[a] : cur + wrap_pi(*pos.angle_rad[a] - cur));
      }
    double tr = t.now();
    for (int a = 0; a < kNumAxes; ++a) tr = std::max(tr, t.in_position_time(a));
    if (!std::isfinite(tr)) return 0;
    t.advance_to(tr + pos.static_s + (pos.rotations.empty() ? 0.0 : pos.align_s));
    for (const TimedRotation& r : pos.rotations) {
      t.command_position(r.axis, t.target(r.axis) + r.angle_rad, r.rate_radps, r.accel_radps2);
      double te = t.now();
      for (int a = 0; a < kNumAxes; ++a) te = std::max(te, t.in_position_time(a));
      if (!std::isfinite(te)) return 0;
      t.advance_to(te + r.dwell_s);
    }
    end = t.now();
  }
  return static_cast<int64_t>(std::ceil(end * q.imu_rate_hz));
}

Calibration truth_calibration(const Scenario& s) {
  Calibration c;
  c.method = "truth";
  c.parameters = s.errors;
  c.sigma = ParamVec::Zero();
  c.has_sigma = true;
  for (int i = kNumParams; i < kNumTerms; ++i)
    if (s.extended[i] != 0.0) c.terms = c.terms.with(term_group(i));
  c.extended.tail<kNumTerms - kNumParams>() = s.extended.tail<kNumTerms - kNumParams>();
  return c;
}

}  // namespace rig::sim
