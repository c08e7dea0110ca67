// rig-run/1 recorded-run directory and rig-calibration/1 file: the types,
// the reader and a streaming writer. The contract is proto/rig-run-format.md
// (a copy of the shared spec); follow it to the letter.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "rig/base/earth.h"
#include "rig/base/imu_errors.h"
#include "rig/base/imu_sample.h"
#include "rig/base/input_error.h"
#include "rig/base/rotation.h"
#include "rig/base/table_axes.h"
#include "rig/base/term_set.h"
#include "rig/proto/can_frame.h"

namespace rig {

/// run.json
struct RunInfo {
  Site site;                      ///< gravity and Earth rate resolved (given or standard)
  bool gravity_given = false;     ///< run.json carried gravity_mps2
  bool earth_rate_given = false;  ///< run.json carried earth_rate_dph
  Geometry geometry = Geometry::horizontal;
  double base_azimuth_rad = 0.0;  ///< psi0: base rotation about Up (rad)
  double imu_rate_hz = 200.0;     ///< nominal IMU sample rate (Hz)
  // Optional (run.json "imu" keys, additions of rig-run/1):
  /// The IMU map the frames were decoded with, file names in the run
  /// directory ("imu.dbc", "imu-map.toml"); both "" = the built-in rig-imu-can/1.
  std::string imu_dbc_file, imu_map_file;
  /// The raw bus capture ("bus.log", candump -L format); "" = none.
  std::string capture_file;
  /// The tick offset a decoder replaying the capture needs (ImuDecoder::set_tick_offset).
  uint64_t capture_tick_offset = 0;
  bool capture_tick_offset_known = false;  ///< false until the first captured sample
  /// The interface name written in bus.log lines (not in run.json).
  std::string capture_interface = "can0";
  /// The unit under test (run.json "unit", optional): "" = not given.
  std::string unit_serial;  ///< serial number
  std::string unit_model;   ///< model (names the acceptance file of the model)
};

/// Why `id` cannot be a unit serial or model ("" = it can): 1 to 64
/// letters, digits, '_', '-' and '.', not starting with '.'.
std::string unit_id_problem(const std::string& id);

/// One table.csv row: the turntable's own readings.
struct TableSample {
  double t_s;      ///< sensor time (s)
  Vec3 angle_rad;  ///< outer, middle, inner angle as reported (rad), unwrapped by the reader
};

/// One steps.csv row; all times sensor time (s).
struct StepWindow {
  int step = 0;
  double align_start_s = 0, rotate_start_s = 0, rotate_end_s = 0, dwell_end_s = 0;
};

/// One static.csv row (optional file): a noise window a plan asked for
/// (a position's static_s), not a calibration step; sensor time (s).
struct StaticWindow {
  double start_s = 0, end_s = 0;
};

/// One temperature.csv row (optional file): the IMU's reported temperature.
struct TemperatureSample {
  double t_s;     ///< sensor time (s)
  double temp_c;  ///< degC
};

/// One imu_status.csv row (optional file): consecutive IMU samples that
/// carried the same non-zero status bits (proto::imu::StatusBit, the
/// IMU's own flags: fault, saturated, warm-up, ...).
struct ImuStatusRun {
  double start_s = 0, end_s = 0;  ///< t_s of the first and the last sample (s)
  unsigned status = 0;            ///< the bits, 1..255
  uint64_t samples = 0;           ///< how many samples
  size_t line = 0;                ///< its imu_status.csv line (0: decoded from a capture)
};

/// Groups IMU samples, fed in time order, into ImuStatusRuns (no
/// allocation: the real-time path and the capture reader share it).
class ImuStatusRunner {
 public:
  /// The sample at t_s with its status bits; true when it ended a run,
  /// which is then in `done`.
  bool add(double t_s, unsigned status, ImuStatusRun& done) {
    if (open_ && status == cur_.status) {
      cur_.end_s = t_s;
      ++cur_.samples;
      return false;
    }
    const bool ended = open_;
    if (ended) done = cur_;
    open_ = status != 0;
    if (open_) cur_ = ImuStatusRun{t_s, t_s, status, 1, 0};
    return ended;
  }
  /// The run still open at the end of the data, if any (then cleared).
  bool finish(ImuStatusRun& done) {
    if (!open_) return false;
    done = cur_;
    open_ = false;
    return true;
  }

 private:
  ImuStatusRun cur_;
  bool open_ = false;
};

struct Run {
  std::filesystem::path dir;
  RunInfo info;
  std::vector<ImuSample> imu;
  std::vector<TableSample> table;
  std::vector<StepWindow> steps;
  /// static.csv (optional file; empty without it), in time order.
  std::vector<StaticWindow> static_windows;
  /// One entry per blank line of imu.csv: the index of the sample after it.
  std::vector<size_t> imu_skipped_lines;
  /// The IMU's status flags: imu_status.csv, or decoded from the capture
  /// (read_run_from_capture). Empty when no sample was flagged or the
  /// recorder wrote no imu_status.csv (imu_status_from is then empty).
  std::vector<ImuStatusRun> imu_status;
  std::string imu_status_from;  ///< "imu_status.csv", the capture's file name, or ""

  /// imu.csv line number of sample `index` (the header is line 1).
  size_t imu_line(size_t index) const {
    size_t skipped = 0;
    while (skipped < imu_skipped_lines.size() && imu_skipped_lines[skipped] <= index) ++skipped;
    return index + 2 + skipped;
  }
};

/// imu.csv time checks against run.json's imu.rate_hz: a row more than
/// this many nominal periods after the previous one is a gap ...
inline constexpr double kMaxGapPeriods = 1.5;
/// ... and the mean rate over the file may differ from rate_hz by this much.
inline constexpr double kMaxRateDeviation = 0.01;

/// Reads and validates a run directory. Throws InputError naming
/// file:line and the fix. Table angles come back unwrapped (continuous).
Run read_run(const std::filesystem::path& dir);
/// The same with the IMU samples decoded from a capture (`rigcal solve
/// --from-candump`) instead of imu.csv, with the IMU map and tick offset
/// run.json names. `counters`, when given, receives the decoder's counters.
struct CaptureCounters {
  uint64_t frames = 0, samples = 0, bad = 0, lost = 0, foreign = 0;
};
Run read_run_from_capture(const std::filesystem::path& dir, const std::filesystem::path& log,
                          CaptureCounters* counters = nullptr);
RunInfo read_run_info(const std::filesystem::path& run_json);
/// Throws InputError for a gap longer than kMaxGapPeriods sample periods or
/// a mean rate off rate_hz by more than kMaxRateDeviation. Blank lines are
/// skipped and, when `skipped_before` is given, recorded there (Run::imu_line).
std::vector<ImuSample> read_imu_csv(const std::filesystem::path& file, double rate_hz,
                                    std::vector<size_t>* skipped_before = nullptr);
std::vector<TableSample> read_table_csv(const std::filesystem::path& file);
std::vector<StepWindow> read_steps_csv(const std::filesystem::path& file);
/// static.csv (optional; an empty list when the file is absent). Throws
/// InputError naming file:line for a bad row, an empty window or windows
/// out of order.
std::vector<StaticWindow> read_static_csv(const std::filesystem::path& file);
/// temperature.csv (optional; an empty list when only the header is there).
/// Throws InputError naming file:line for a bad row, a time that does not
/// increase or a temperature outside kTemperatureRangeC.
std::vector<TemperatureSample> read_temperature_csv(const std::filesystem::path& file);
/// The temperatures temperature.csv may hold (degC): an IMU's operating range and more.
inline constexpr double kTemperatureRangeC[2] = {-100.0, 200.0};
/// imu_status.csv (optional; an empty list when the file is absent or has
/// only its header). Throws InputError naming file:line for a bad row, a
/// status outside 1..255, a sample count that is not a positive integer or
/// does not fit the span, or runs out of time order.
std::vector<ImuStatusRun> read_imu_status_csv(const std::filesystem::path& file);

/// Unwraps table angles in place: a jump of more than 180 deg between two
/// readings is taken as a wrap of the [0, 360) range.
void unwrap_table_angles(std::vector<TableSample>& table);

/// Writes a run directory as it is recorded: run.json at open, then rows
/// appended through buffered files; flush() pushes them to the kernel so a
/// crash loses only what came after the last flush.
class RunWriter {
 public:
  /// Creates `dir` (and parents). Throws InputError if it cannot be written.
  RunWriter(const std::filesystem::path& dir, const RunInfo& info, bool write_gravity = true,
            bool write_earth_rate = true);
  ~RunWriter();
  RunWriter(const RunWriter&) = delete;
  RunWriter& operator=(const RunWriter&) = delete;

  void append_imu(const ImuSample& s);
  /// Angles in rad; written in degrees as the spec says.
  void append_table(double t_s, const Vec3& angle_rad);
  void append_step(const StepWindow& w);
  /// static.csv: created (header) by open_static() or the first row.
  void open_static();
  void append_static(const StaticWindow& w);
  /// bus.log (RunInfo::capture_file set): a frame as received, stamped
  /// with sensor time (us). Buffered: no allocation, a write only when full.
  void append_frame(uint64_t t_us, const proto::CanFrame& f);
  bool capturing() const { return capture_ != nullptr; }
  /// Records the capture's tick offset in run.json (rewritten atomically).
  void set_capture_tick_offset(uint64_t ticks);
  /// Creates temperature.csv (header only until rows come); call before
  /// recording starts. Without it append_temperature() does nothing.
  void open_temperature();
  void append_temperature(double t_s, double temp_c);
  /// Creates imu_status.csv (header only until a flagged sample comes);
  /// call before recording starts. Without it append_imu_status() does nothing.
  void open_imu_status();
  void append_imu_status(const ImuStatusRun& r);
  void flush();
  void close();
  const std::filesystem::path& dir() const { return dir_; }

 private:
  struct File;
  std::filesystem::path dir_;
  std::unique_ptr<File> imu_, table_, steps_, static_, capture_, temperature_, imu_status_;
  RunInfo info_;
  bool write_gravity_, write_earth_rate_;
};

/// run.json text for `info` (gravity / Earth rate keys optional).
std::string run_json_text(const RunInfo& info, bool write_gravity, bool write_earth_rate);

/// rig-calibration/1
struct Calibration {
  std::string method;                 ///< "systematic", "separated", "truth", ...
  ImuErrors parameters;               ///< SI
  ParamVec sigma = ParamVec::Zero();  ///< predicted 1-sigma, SI
  bool has_sigma = false;
  /// Written although a quality check failed (`rigcal solve --force`);
  /// `reason` says which. Users of a forced calibration should say so.
  bool forced = false;
  std::string reason;
  /// The term set estimated (or simulated, for "truth"); core for files
  /// without "terms".
  TermSet terms;
  /// The terms beyond the core (indices >= kNumParams, SI) and their sigma;
  /// the first 21 entries stay zero (the core is `parameters`, `sigma`).
  TermVec extended = TermVec::Zero();
  TermVec extended_sigma = TermVec::Zero();
  /// Covariance of the estimated terms (SI), rows and columns named in
  /// covariance_names; empty when the file has none.
  std::vector<std::string> covariance_names;
  Eigen::MatrixXd covariance;

  /// parameters and extended together.
  ExtendedErrors all_errors() const {
    ExtendedErrors e(parameters);
    e.k.tail<kNumTerms - kNumParams>() = extended.tail<kNumTerms - kNumParams>();
    return e;
  }
};

/// Reads a rig-calibration/1 file; throws InputError naming a missing or
/// bad parameter.
Calibration read_calibration(const std::filesystem::path& file);
/// Writes it atomically (temporary file, then rename). `extra` is merged in
/// as additional top-level keys (a JSON object text, may be empty).
void write_calibration(const std::filesystem::path& file, const Calibration& c,
                       const std::string& extra_json_object = "");
/// The rig-calibration/1 document write_calibration() writes, as compact
/// JSON text (e.g. to embed one calibration inside another file).
std::string calibration_json_text(const Calibration& c, const std::string& extra_json_object = "");

}  // namespace rig
