// rig-run/1 reader and writer; see run_format.h.
#include "rig/proto/run_format.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "rig/proto/atomic_file.h"
#include "rig/proto/candump.h"
#include "rig/proto/csv.h"
#include "rig/proto/imu_decoder.h"

namespace rig {
namespace fs = std::filesystem;
using nlohmann::json;

bool parse_finite_double(std::string_view f, double& out) {
  while (!f.empty() && (f.front() == ' ' || f.front() == '\t')) f.remove_prefix(1);
  while (!f.empty() && (f.back() == ' ' || f.back() == '\t' || f.back() == '\r'))
    f.remove_suffix(1);
  if (f.empty()) return false;
  const char* b = f.data();
  if (*b == '+') ++b;  // from_chars does not take a leading '+'
  auto r = std::from_chars(b, f.data() + f.size(), out);
  return r.ec == std::errc() && r.ptr == f.data() + f.size() && std::isfinite(out);
}

namespace {

constexpr double kStepTimeEps = 1e-6;  // s

/// Reads a text file line by line through a fixed buffer (bounded memory).
class LineReader {
 public:
  explicit LineReader(const fs::path& p) : path_(p) {
    fd_ = ::open(p.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0)
      throw InputError(p.string() + ": cannot open (" + std::strerror(errno) +
                       "); check the run directory holds every file of rig-run/1");
    buf_.resize(1 << 22);
  }
  ~LineReader() {
    if (fd_ >= 0) ::close(fd_);
  }
  /// Next line without its '\n'; false at end of file.
  bool next(std::string_view& line) {
    for (;;) {
      const char* nl = static_cast<const char*>(std::memchr(buf_.data() + pos_, '\n', end_ - pos_));
      if (nl) {
        line = std::string_view(buf_.data() + pos_, nl - (buf_.data() + pos_));
        pos_ = nl - buf_.data() + 1;
        ++line_no_;
        return true;
      }
      if (eof_) {
        if (pos_ == end_) return false;
        line = std::string_view(buf_.data() + pos_, end_ - pos_);
        pos_ = end_;
        ++line_no_;
        return true;
      }
      // Move the partial line to the front and read more.
      std::memmove(buf_.data(), buf_.data() + pos_, end_ - pos_);
      end_ -= pos_;
      pos_ = 0;
      if (end_ == buf_.size()) buf_.resize(buf_.size() * 2);
      ssize_t n = ::read(fd_, buf_.data() + end_, buf_.size() - end_);
      if (n < 0) {
        if (errno == EINTR) continue;
        throw InputError(path_.string() + ": read error (" + std::strerror(errno) + ")");
      }
      if (n == 0) eof_ = true;
      end_ += static_cast<size_t>(n);
    }
  }
  size_t line_no() const { return line_no_; }
  std::string where() const { return path_.filename().string() + ":" + std::to_string(line_no_); }

 private:
  fs::path path_;
  int fd_ = -1;
  std::string buf_;
  size_t pos_ = 0, end_ = 0, line_no_ = 0;
  bool eof_ = false;
};

/// Splits a CSV row into exactly N numbers or throws naming the column.
template <int N>
void parse_row(std::string_view line, const LineReader& r, const char* const* names,
               double (&out)[N]) {
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  int col = 0;
  size_t start = 0;
  for (;;) {
    size_t comma = line.find(',', start);
    std::string_view field = line.substr(
        start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    if (col >= N)
      throw InputError(r.where() + ": more than " + std::to_string(N) +
                       " columns; each row must have exactly " + std::to_string(N));
    if (!parse_finite_double(field, out[col]))
      throw InputError(r.where() + ": column " + std::to_string(col + 1) + " (" + names[col] +
                       ") \"" + std::string(field.substr(0, 40)) +
                       "\" is not a finite number; fix or remove the row");
    ++col;
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  if (col != N)
    throw InputError(r.where() + ": " + std::to_string(col) + " columns, expected " +
                     std::to_string(N) + " (" + names[col] + " is missing)");
}

void expect_header(LineReader& r, std::string_view expected) {
  std::string_view line;
  if (!r.next(line))
    throw InputError(r.where() + ": file is empty; expected the header \"" + std::string(expected) +
                     "\"");
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  if (line.size() >= 3 && line.substr(0, 3) == "\xEF\xBB\xBF") line.remove_prefix(3);
  if (line != expected)
    throw InputError(r.where() + ": header \"" + std::string(line.substr(0, 120)) +
                     "\" is not the rig-run/1 header \"" + std::string(expected) + "\"");
}

double json_number(const json& j, const char* key, const std::string& where) {
  if (!j.contains(key)) throw InputError(where + ": missing key \"" + key + "\"");
  const json& v = j.at(key);
  if (!v.is_number() || !std::isfinite(v.get<double>()))
    throw InputError(where + ": \"" + key + "\" must be a finite number");
  return v.get<double>();
}

std::string fmt_g(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

/// A finite number in [lo, hi]; `why` says where the range comes from.
double json_number_in(const json& j, const char* key, const std::string& where, double lo,
                      double hi, const char* unit, const char* why) {
  const double v = json_number(j, key, where);
  if (!(v >= lo && v <= hi))
    throw InputError(where + "." + key + " = " + fmt_g(v) + " is outside [" + fmt_g(lo) + ", " +
                     fmt_g(hi) + "] " + unit + " (" + why + "); fix run.json");
  return v;
}

/// The library's text without its "[json.exception.xxx.nnn] " prefix.
std::string json_error_text(const json::exception& e) {
  std::string m = e.what();
  if (!m.empty() && m.front() == '[') {
    const auto close = m.find("] ");
    if (close != std::string::npos) m.erase(0, close + 2);
  }
  return m;
}

/// Parses a JSON file; `missing_hint` completes the message when it cannot be opened.
json read_json_file(const fs::path& p, const std::string& missing_hint) {
  std::ifstream in(p);
  if (!in) throw InputError(p.string() + ": cannot open" + missing_hint);
  try {
    return json::parse(in);
  } catch (const json::exception& e) {  // syntax, number overflow (1e400), invalid UTF-8
    throw InputError(p.string() + ": not valid JSON (" + json_error_text(e) + ")");
  }
}

}  // namespace

static RunInfo read_run_info_json(const fs::path& p) {
  const json j = read_json_file(p, "; a rig-run/1 directory must contain run.json");
  const std::string w = p.filename().string();
  if (!j.is_object()) throw InputError(w + ": top level must be a JSON object");
  if (!j.contains("format") || !j["format"].is_string())
    throw InputError(w + ": missing \"format\"; expected \"rig-run/1\"");
  if (j["format"] != "rig-run/1")
    throw InputError(w + ": format \"" + j["format"].get<std::string>() +
                     "\" is not supported; this reader reads \"rig-run/1\"");
  RunInfo info;
  for (const char* section : {"site", "turntable", "imu"})
    if (!j.contains(section) || !j[section].is_object())
      throw InputError(w + ": missing object \"" + section + "\"");
  // Reader ranges (proto/rig-run-format.md "Reader checks"): what a rig on
  // the Earth's surface can have; anything else is a unit or typing error.
  const json& site = j["site"];
  const double lat_deg =
      json_number_in(site, "latitude_deg", w + ": site", -90, 90, "deg", "geodetic latitude");
  info.site.latitude_rad = lat_deg * kDeg;
  info.site.height_m = site.contains("height_m")
                           ? json_number_in(site, "height_m", w + ": site", -11000, 9000, "m",
                                            "the Earth's surface spans -10994 m to 8849 m")
                           : 0.0;
  if (site.contains("gravity_mps2") && !site["gravity_mps2"].is_null()) {
    info.site.gravity_mps2 = json_number_in(site, "gravity_mps2", w + ": site", 9.7, 9.9, "m/s^2",
                                            "gravity on the Earth's surface is 9.76 to 9.84 m/s^2");
    info.gravity_given = true;
  } else {
    info.site.gravity_mps2 = wgs84_normal_gravity(info.site.latitude_rad, info.site.height_m);
  }
  if (site.contains("earth_rate_dph") && !site["earth_rate_dph"].is_null()) {
    info.site.earth_rate_radps =
        json_number_in(site, "earth_rate_dph", w + ": site", 15.0, 15.1, "deg/h",
                       "the Earth turns at 15.04107 deg/h; 15.0 is the solar-day rate") *
        kDegPerHour;
    info.earth_rate_given = true;
  } else {
    info.site.earth_rate_radps = kEarthRateWgs84;
  }
  const json& tt = j["turntable"];
  if (!tt.contains("geometry") || !tt["geometry"].is_string())
    throw InputError(w + ": turntable.geometry missing; use \"horizontal\" or \"vertical\"");
  const std::string geom = tt["geometry"];
  if (geom == "horizontal")
    info.geometry = Geometry::horizontal;
  else if (geom == "vertical")
    info.geometry = Geometry::vertical;
  else
    throw InputError(w + ": turntable.geometry \"" + geom +
                     "\" unknown; use \"horizontal\" or \"vertical\"");
  info.base_azimuth_rad = (tt.contains("base_azimuth_deg")
                               ? json_number_in(tt, "base_azimuth_deg", w + ": turntable", -360,
                                                360, "deg", "an azimuth; give it within one turn")
                               : 0.0) *
                          kDeg;
  const json& imu = j["imu"];
  info.imu_rate_hz =
      json_number_in(imu, "rate_hz", w + ": imu", 1, 1e5, "Hz", "the IMU's sample rate");
  // Optional: the IMU map and the capture (file names inside the run directory).
  auto file_name = [&](const json& o, const char* key, const std::string& where) -> std::string {
    if (!o.contains(key)) return "";
    const json& v = o[key];
    if (!v.is_string() || v.get<std::string>().empty() ||
        v.get<std::string>().find('/') != std::string::npos || v.get<std::string>().front() == '.')
      throw InputError(w + ": " + where + "." + key +
                       " must name a file in the run directory (no '/'); fix run.json");
    return v.get<std::string>();
  };
  info.imu_dbc_file = file_name(imu, "dbc", "imu");
  info.imu_map_file = file_name(imu, "map", "imu");
  if (info.imu_dbc_file.empty() != info.imu_map_file.empty())
    throw InputError(w + ": imu." + (info.imu_dbc_file.empty() ? "map" : "dbc") + " without imu." +
                     (info.imu_dbc_file.empty() ? "dbc" : "map") +
                     "; an IMU map and its DBC file go together; fix run.json");
  if (imu.contains("capture")) {
    const json& c = imu["capture"];
    if (!c.is_object())
      throw InputError(w + ": imu.capture must be an object {\"file\": ..., \"tick_offset\": N}");
    info.capture_file = file_name(c, "file", "imu.capture");
    if (info.capture_file.empty()) throw InputError(w + ": imu.capture.file is missing");
    if (c.contains("tick_offset")) {
      if (!c["tick_offset"].is_number_unsigned())
        throw InputError(w + ": imu.capture.tick_offset must be a whole number >= 0");
      info.capture_tick_offset = c["tick_offset"].get<uint64_t>();
      info.capture_tick_offset_known = true;
    }
  }
  if (j.contains("unit")) {
    const json& unit = j["unit"];
    if (!unit.is_object()) throw InputError(w + ": \"unit\" must be an object");
    for (const auto& [key, out] :
         {std::pair{"serial", &info.unit_serial}, std::pair{"model", &info.unit_model}}) {
      if (!unit.contains(key)) continue;
      if (!unit[key].is_string()) throw InputError(w + ": unit." + key + " must be a string");
      *out = unit[key].get<std::string>();
      if (const std::string p = unit_id_problem(*out); !p.empty())
        throw InputError(w + ": unit." + key + " " + p + "; fix run.json");
    }
  }
  return info;
}

std::string unit_id_problem(const std::string& id) {
  if (id.empty() || id.size() > 64) return "must be 1 to 64 characters";
  if (id.front() == '.') return "must not start with '.'";
  for (const char c : id)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-' && c != '.')
      return "\"" + id + "\" may hold only letters, digits, '_', '-' and '.'";
  return "";
}

RunInfo read_run_info(const fs::path& p) {
  try {
    return read_run_info_json(p);
  } catch (const json::exception& e) {  // a type error this reader did not check for
    throw InputError(p.filename().string() + ": " + json_error_text(e) + "; fix run.json");
  }
}

std::vector<ImuSample> read_imu_csv(const fs::path& p, double rate_hz,
                                    std::vector<size_t>* skipped_before) {
  static const char* const names[] = {"t_s",      "dtheta_x_rad", "dtheta_y_rad", "dtheta_z_rad",
                                      "dv_x_mps", "dv_y_mps",     "dv_z_mps",     ""};
  LineReader r(p);
  expect_header(r, "t_s,dtheta_x_rad,dtheta_y_rad,dtheta_z_rad,dv_x_mps,dv_y_mps,dv_z_mps");
  std::vector<ImuSample> out;
  std::error_code ec;
  const auto size = fs::file_size(p, ec);
  if (!ec) out.reserve(size / 100 + 16);  // rows are ~130 bytes; a guess, not a limit
  std::string_view line;
  double v[7];
  double t_prev = -INFINITY;
  const double period_s = 1.0 / rate_hz;
  const double max_gap_s = kMaxGapPeriods * period_s;
  while (r.next(line)) {
    if (line.empty() || line == "\r") {
      if (skipped_before) skipped_before->push_back(out.size());
      continue;
    }
    parse_row<7>(line, r, names, v);
    if (!(v[0] > t_prev))
      throw InputError(r.where() + ": t_s " + std::to_string(v[0]) +
                       " does not increase (previous row " + std::to_string(t_prev) +
                       "); rows must be in strictly increasing time");
    if (!out.empty() && v[0] - t_prev > max_gap_s)
      throw InputError(r.where() + ": t_s " + fmt_g(v[0]) + " is " + fmt_g(v[0] - t_prev) +
                       " s after the previous row, " + fmt_g((v[0] - t_prev) / period_s) +
                       " sample periods of run.json's imu.rate_hz " + fmt_g(rate_hz) +
                       " Hz (at most " + fmt_g(kMaxGapPeriods) +
                       "): samples were lost or the clock jumped; record the run again");
    t_prev = v[0];
    out.push_back(ImuSample{v[0], Vec3(v[1], v[2], v[3]), Vec3(v[4], v[5], v[6])});
  }
  if (out.empty()) throw InputError(p.filename().string() + ": no samples after the header");
  if (out.size() > 1) {
    const double measured_hz =
        static_cast<double>(out.size() - 1) / (out.back().t_s - out.front().t_s);
    if (std::abs(measured_hz / rate_hz - 1.0) > kMaxRateDeviation)
      throw InputError(
          p.filename().string() + ":2-" + std::to_string(r.line_no()) + ": the samples come at " +
          fmt_g(measured_hz) + " Hz, " + fmt_g(100.0 * (measured_hz / rate_hz - 1.0)) +
          " % off run.json's imu.rate_hz " + fmt_g(rate_hz) + " Hz (at most " +
          fmt_g(100.0 * kMaxRateDeviation) + " %); fix imu.rate_hz or the time stamps");
  }
  return out;
}

void unwrap_table_angles(std::vector<TableSample>& table) {
  for (size_t i = 1; i < table.size(); ++i)
    for (int a = 0; a < 3; ++a) {
      double d = table[i].angle_rad[a] - table[i - 1].angle_rad[a];
      // Only shift by whole turns: a reading never moves 180 deg between samples.
      double turns = std::round(d / (2 * kPi));
      table[i].angle_rad[a] -= turns * 2 * kPi;
    }
}

std::vector<TableSample> read_table_csv(const fs::path& p) {
  static const char* const names[] = {"t_s", "outer_deg", "middle_deg", "inner_deg", ""};
  LineReader r(p);
  expect_header(r, "t_s,outer_deg,middle_deg,inner_deg");
  std::vector<TableSample> out;
  std::string_view line;
  double v[4];
  double t_prev = -INFINITY;
  while (r.next(line)) {
    if (line.empty() || line == "\r") continue;
    parse_row<4>(line, r, names, v);
    if (!(v[0] > t_prev))
      throw InputError(r.where() + ": t_s " + std::to_string(v[0]) +
                       " does not increase; rows must be in strictly increasing time");
    t_prev = v[0];
    out.push_back(TableSample{v[0], Vec3(v[1], v[2], v[3]) * kDeg});
  }
  if (out.empty()) throw InputError(p.filename().string() + ": no samples after the header");
  unwrap_table_angles(out);
  return out;
}

std::vector<StepWindow> read_steps_csv(const fs::path& p) {
  static const char* const names[] = {"step",         "align_start_s", "rotate_start_s",
                                      "rotate_end_s", "dwell_end_s",   ""};
  LineReader r(p);
  expect_header(r, "step,align_start_s,rotate_start_s,rotate_end_s,dwell_end_s");
  std::vector<StepWindow> out;
  std::string_view line;
  double v[5];
  while (r.next(line)) {
    if (line.empty() || line == "\r") continue;
    parse_row<5>(line, r, names, v);
    StepWindow w{static_cast<int>(v[0]), v[1], v[2], v[3], v[4]};
    if (v[0] != std::floor(v[0]) || w.step != static_cast<int>(out.size()) + 1)
      throw InputError(r.where() + ": step " + std::to_string(v[0]) + " should be " +
                       std::to_string(out.size() + 1) + "; steps are numbered 1..N in order");
    if (!(w.align_start_s < w.rotate_start_s && w.rotate_start_s <= w.rotate_end_s &&
          w.rotate_end_s < w.dwell_end_s))
      throw InputError(r.where() +
                       ": times must satisfy align_start_s < rotate_start_s <= "
                       "rotate_end_s < dwell_end_s");
    if (!out.empty()) {
      // Steps follow each other: a step may align on the previous dwell,
      // but its windows never reach back into the previous rotation, and
      // it rotates only after the previous dwell.
      const StepWindow& prev = out.back();
      if (w.align_start_s < prev.rotate_end_s - kStepTimeEps ||
          w.rotate_start_s < prev.dwell_end_s - kStepTimeEps)
        throw InputError(r.where() + ": step " + std::to_string(w.step) + " overlaps step " +
                         std::to_string(prev.step) +
                         ": align_start_s must be >= its rotate_end_s " + fmt_g(prev.rotate_end_s) +
                         " and rotate_start_s >= its dwell_end_s " + fmt_g(prev.dwell_end_s) +
                         "; steps.csv must list the steps in order");
    }
    out.push_back(w);
  }
  if (out.empty()) throw InputError(p.filename().string() + ": no steps after the header");
  return out;
}

std::vector<StaticWindow> read_static_csv(const fs::path& p) {
  std::vector<StaticWindow> out;
  if (!fs::exists(p)) return out;
  static const char* const names[] = {"start_s", "end_s", ""};
  LineReader r(p);
  expect_header(r, "start_s,end_s");
  std::string_view line;
  double v[2];
  double prev_end = -INFINITY;
  while (r.next(line)) {
    if (line.empty() || line == "\r") continue;
    parse_row<2>(line, r, names, v);
    if (!(v[0] < v[1]))
      throw InputError(r.where() + ": start_s " + fmt_g(v[0]) + " must be before end_s " +
                       fmt_g(v[1]) + "; a static window has a length");
    if (!(v[0] >= prev_end))
      throw InputError(r.where() + ": start_s " + fmt_g(v[0]) +
                       " is before the previous window's end_s " + fmt_g(prev_end) +
                       "; list the windows in time order, without overlap");
    prev_end = v[1];
    out.push_back(StaticWindow{v[0], v[1]});
  }
  return out;
}

std::vector<TemperatureSample> read_temperature_csv(const fs::path& p) {
  static const char* const names[] = {"t_s", "temp_c", ""};
  LineReader r(p);
  expect_header(r, "t_s,temp_c");
  std::vector<TemperatureSample> out;
  std::string_view line;
  double v[2];
  double t_prev = -INFINITY;
  while (r.next(line)) {
    if (line.empty() || line == "\r") continue;
    parse_row<2>(line, r, names, v);
    if (!(v[0] > t_prev))
      throw InputError(r.where() + ": t_s " + fmt_g(v[0]) +
                       " does not increase; rows must be in strictly increasing time");
    if (!(v[1] >= kTemperatureRangeC[0] && v[1] <= kTemperatureRangeC[1]))
      throw InputError(r.where() + ": temp_c " + fmt_g(v[1]) + " is outside [" +
                       fmt_g(kTemperatureRangeC[0]) + ", " + fmt_g(kTemperatureRangeC[1]) +
                       "] degC; the column is degrees Celsius");
    t_prev = v[0];
    out.push_back(TemperatureSample{v[0], v[1]});
  }
  return out;
}

std::vector<ImuStatusRun> read_imu_status_csv(const fs::path& p) {
  std::vector<ImuStatusRun> out;
  if (!fs::exists(p)) return out;
  static const char* const names[] = {"start_s", "end_s", "status", "samples", ""};
  LineReader r(p);
  expect_header(r, "start_s,end_s,status,samples");
  std::string_view line;
  double v[4];
  double prev_end = -INFINITY;
  while (r.next(line)) {
    if (line.empty() || line == "\r") continue;
    parse_row<4>(line, r, names, v);
    if (!(v[0] <= v[1]))
      throw InputError(r.where() + ": start_s " + fmt_g(v[0]) + " is after end_s " + fmt_g(v[1]) +
                       "; a row spans its first to its last flagged sample");
    if (!(v[0] > prev_end))
      throw InputError(r.where() + ": start_s " + fmt_g(v[0]) +
                       " is not after the previous row's end_s " + fmt_g(prev_end) +
                       "; list the rows in time order, without overlap");
    if (!(v[2] >= 1 && v[2] <= 255 && v[2] == std::floor(v[2])))
      throw InputError(r.where() + ": status " + fmt_g(v[2]) +
                       " is not an integer in 1..255; the column holds the IMU's status bits "
                       "(proto/imu-can.md), and a row only flagged samples");
    if (!(v[3] >= 1 && v[3] <= 9e15 && v[3] == std::floor(v[3])))
      throw InputError(r.where() + ": samples " + fmt_g(v[3]) +
                       " is not a positive integer; it counts the flagged samples of the row");
    if ((v[3] == 1) != (v[0] == v[1]))
      throw InputError(r.where() + ": " + fmt_g(v[3]) + " sample(s) from " + fmt_g(v[0]) + " to " +
                       fmt_g(v[1]) + " s: one sample has start_s = end_s, more than one do not");
    prev_end = v[1];
    out.push_back(ImuStatusRun{v[0], v[1], static_cast<unsigned>(v[2]), static_cast<uint64_t>(v[3]),
                               r.line_no()});
  }
  return out;
}

namespace {
/// steps.csv's windows against the IMU data's span.
void check_steps_against_imu(const Run& run) {
  const double t0 = run.imu.front().t_s - 1.0 / run.info.imu_rate_hz;
  const double t1 = run.imu.back().t_s;
  for (const auto& s : run.steps) {
    if (s.align_start_s < t0 - 1e-9 || s.dwell_end_s > t1 + 1e-9)
      throw InputError("steps.csv: step " + std::to_string(s.step) + " window [" +
                       std::to_string(s.align_start_s) + ", " + std::to_string(s.dwell_end_s) +
                       "] s lies outside the IMU data [" + std::to_string(t0) + ", " +
                       std::to_string(t1) +
                       "] s; the recording is incomplete or steps.csv is wrong");
  }
  for (const auto& w : run.static_windows)
    if (w.start_s < t0 - 1e-9 || w.end_s > t1 + 1e-9)
      throw InputError("static.csv: window [" + fmt_g(w.start_s) + ", " + fmt_g(w.end_s) +
                       "] s lies outside the IMU data [" + fmt_g(t0) + ", " + fmt_g(t1) +
                       "] s; the recording is incomplete or static.csv is wrong");
  // A recording ends with its last dwell (or static window); an aborted one
  // up to a position move and a step (or static window) later. More data
  // after that than twice the longest step or static window means
  // steps.csv lost rows (the solve would use part of the run and say nothing).
  double longest_s = 0, last_end_s = run.steps.back().dwell_end_s;
  for (const auto& s : run.steps) longest_s = std::max(longest_s, s.dwell_end_s - s.align_start_s);
  for (const auto& w : run.static_windows) {
    longest_s = std::max(longest_s, w.end_s - w.start_s);
    last_end_s = std::max(last_end_s, w.end_s);
  }
  const double trailing_s = t1 - last_end_s;
  if (trailing_s > 2.0 * longest_s)
    throw InputError("steps.csv: " + std::to_string(run.steps.size()) + " steps end at " +
                     fmt_g(run.steps.back().dwell_end_s) + " s, but imu.csv goes on to " +
                     fmt_g(t1) + " s (" + fmt_g(trailing_s) +
                     " s unused, more than twice the longest step): steps.csv is incomplete; "
                     "restore its missing rows");
}

}  // namespace

Run read_run(const fs::path& dir) {
  if (!fs::is_directory(dir))
    throw InputError(dir.string() + ": not a directory; give a rig-run/1 run directory");
  Run run;
  run.dir = dir;
  run.info = read_run_info(dir / "run.json");
  run.steps = read_steps_csv(dir / "steps.csv");
  run.static_windows = read_static_csv(dir / "static.csv");
  run.table = read_table_csv(dir / "table.csv");
  run.imu = read_imu_csv(dir / "imu.csv", run.info.imu_rate_hz, &run.imu_skipped_lines);
  if (fs::exists(dir / "imu_status.csv")) {
    run.imu_status = read_imu_status_csv(dir / "imu_status.csv");
    run.imu_status_from = "imu_status.csv";
  }
  check_steps_against_imu(run);
  return run;
}

Run read_run_from_capture(const fs::path& dir, const fs::path& log, CaptureCounters* counters) {
  if (!fs::is_directory(dir))
    throw InputError(dir.string() + ": not a directory; give a rig-run/1 run directory");
  Run run;
  run.dir = dir;
  run.info = read_run_info(dir / "run.json");
  if (!run.info.capture_file.empty() && !run.info.capture_tick_offset_known)
    throw InputError((dir / "run.json").string() +
                     ": imu.capture has no tick_offset (the run ended before its first captured "
                     "sample); the capture cannot be replayed");
  run.steps = read_steps_csv(dir / "steps.csv");
  run.static_windows = read_static_csv(dir / "static.csv");
  run.table = read_table_csv(dir / "table.csv");
  proto::imu::ImuMapFiles files;
  if (!run.info.imu_map_file.empty())
    files = {dir / run.info.imu_dbc_file, dir / run.info.imu_map_file};
  proto::imu::ImuDecoder dec = proto::imu::load_imu_decoder(files, proto::dbc::kMaxMessageBytes);
  dec.set_tick_offset(run.info.capture_tick_offset);
  int warmup = dec.warmup_samples();
  const double rate_hz = run.info.imu_rate_hz;
  double t_prev = -INFINITY;
  const std::string where = log.filename().string();
  ImuStatusRunner status_runner;
  ImuStatusRun flagged;
  auto deliver = [&](const proto::imu::Reading& r) {
    if (warmup > 0) {  // the live decoder delivered these from frames before the capture
      --warmup;
      return;
    }
    if (!(r.t_s > t_prev))
      throw InputError(where + ": sample " + std::to_string(run.imu.size() + 1) + " at t " +
                       fmt_g(r.t_s) + " s does not follow the previous one (" + fmt_g(t_prev) +
                       " s); the IMU clock restarted within the capture");
    if (!run.imu.empty() && r.t_s - t_prev > kMaxGapPeriods / rate_hz)
      throw InputError(where + ": sample " + std::to_string(run.imu.size() + 1) + " at t " +
                       fmt_g(r.t_s) + " s is " + fmt_g((r.t_s - t_prev) * rate_hz) +
                       " sample periods after the previous one (at most " + fmt_g(kMaxGapPeriods) +
                       "): samples were lost; record the run again");
    t_prev = r.t_s;
    run.imu.push_back(ImuSample{r.t_s, Vec3(r.dtheta_rad[0], r.dtheta_rad[1], r.dtheta_rad[2]),
                                Vec3(r.dv_mps[0], r.dv_mps[1], r.dv_mps[2])});
    if (status_runner.add(r.t_s, r.status, flagged)) run.imu_status.push_back(flagged);
  };
  std::error_code ec;
  const auto size = fs::file_size(log, ec);
  if (!ec) run.imu.reserve(size / 150 + 16);  // ~4 lines of ~38 bytes per sample; a guess
  proto::imu::Reading r;
  proto::candump::read_file(log, [&](const proto::candump::Record& rec) {
    if (dec.push(rec.frame, r) != proto::imu::FrameEvent::sample) return;
    deliver(r);
    while (dec.pop(r)) deliver(r);
  });
  if (run.imu.empty())
    throw InputError(where + ": no IMU sample decoded from " +
                     std::to_string(dec.counters().frames) + " frames (" + dec.describe() +
                     "); is it the capture of this run?");
  if (status_runner.finish(flagged)) run.imu_status.push_back(flagged);
  run.imu_status_from = where;
  if (counters) {
    const auto& c = dec.counters();
    *counters = {c.frames, c.samples, c.bad_checksum + c.incomplete + c.malformed, c.lost,
                 c.foreign};
  }
  check_steps_against_imu(run);
  return run;
}

// ---------------------------------------------------------------- writer

std::string run_json_text(const RunInfo& info, bool write_gravity, bool write_earth_rate) {
  json site = {{"latitude_deg", info.site.latitude_rad / kDeg}, {"height_m", info.site.height_m}};
  if (write_gravity) site["gravity_mps2"] = info.site.gravity_mps2;
  if (write_earth_rate) site["earth_rate_dph"] = info.site.earth_rate_radps / kDegPerHour;
  json j = {{"format", "rig-run/1"},
            {"site", site},
            {"turntable",
             {{"geometry", info.geometry == Geometry::horizontal ? "horizontal" : "vertical"},
              {"base_azimuth_deg", info.base_azimuth_rad / kDeg}}},
            {"imu", {{"rate_hz", info.imu_rate_hz}}}};
  if (!info.imu_map_file.empty()) {
    j["imu"]["dbc"] = info.imu_dbc_file;
    j["imu"]["map"] = info.imu_map_file;
  }
  if (!info.capture_file.empty()) {
    j["imu"]["capture"] = {{"file", info.capture_file}};
    if (info.capture_tick_offset_known)
      j["imu"]["capture"]["tick_offset"] = info.capture_tick_offset;
  }
  if (!info.unit_serial.empty()) j["unit"]["serial"] = info.unit_serial;
  if (!info.unit_model.empty()) j["unit"]["model"] = info.unit_model;
  return j.dump(2) + "\n";
}

struct RunWriter::File {
  File(const fs::path& p, std::string_view header) : path(p) {
    fd = ::open(p.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0)
      throw InputError(p.string() + ": cannot create (" + std::strerror(errno) +
                       "); choose a writable output directory");
    buf.reserve(1 << 20);
    if (header.empty()) return;
    buf.append(header);
    buf.push_back('\n');
  }
  ~File() {
    try {
      flush();
    } catch (...) {
    }
    if (fd >= 0) ::close(fd);
  }
  void maybe_flush() {
    if (buf.size() > (1 << 20) - 256) flush();
  }
  void flush() {
    size_t off = 0;
    while (off < buf.size()) {
      ssize_t n = ::write(fd, buf.data() + off, buf.size() - off);
      if (n < 0) {
        if (errno == EINTR) continue;
        const int err = errno;
        buf.erase(0, off);  // what reached the file is not written again by a retry
        throw InputError(path.string() + ": write failed (" + std::strerror(err) + ")");
      }
      off += static_cast<size_t>(n);
    }
    buf.clear();
  }
  fs::path path;
  int fd = -1;
  std::string buf;
};

RunWriter::RunWriter(const fs::path& dir, const RunInfo& info, bool write_gravity,
                     bool write_earth_rate)
    : dir_(dir), info_(info), write_gravity_(write_gravity), write_earth_rate_(write_earth_rate) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir))
    throw InputError(dir.string() + ": cannot create the run directory (" + ec.message() +
                     "); choose a writable path");
  {
    std::ofstream j(dir / "run.json");
    j << run_json_text(info, write_gravity, write_earth_rate);
    if (!j) throw InputError((dir / "run.json").string() + ": cannot write");
  }
  imu_ = std::make_unique<File>(
      dir / "imu.csv", "t_s,dtheta_x_rad,dtheta_y_rad,dtheta_z_rad,dv_x_mps,dv_y_mps,dv_z_mps");
  table_ = std::make_unique<File>(dir / "table.csv", "t_s,outer_deg,middle_deg,inner_deg");
  steps_ = std::make_unique<File>(dir / "steps.csv",
                                  "step,align_start_s,rotate_start_s,rotate_end_s,dwell_end_s");
  if (!info.capture_file.empty()) capture_ = std::make_unique<File>(dir / info.capture_file, "");
}

RunWriter::~RunWriter() = default;

void RunWriter::append_imu(const ImuSample& s) {
  std::string& b = imu_->buf;
  append_double(b, s.t_s);
  for (int i = 0; i < 3; ++i) {
    b.push_back(',');
    append_double(b, s.dtheta_b[i]);
  }
  for (int i = 0; i < 3; ++i) {
    b.push_back(',');
    append_double(b, s.dv_b[i]);
  }
  b.push_back('\n');
  imu_->maybe_flush();
}

void RunWriter::append_table(double t_s, const Vec3& angle_rad) {
  std::string& b = table_->buf;
  append_double(b, t_s);
  for (int i = 0; i < 3; ++i) {
    b.push_back(',');
    append_double(b, angle_rad[i] / kDeg);
  }
  b.push_back('\n');
  table_->maybe_flush();
}

void RunWriter::append_step(const StepWindow& w) {
  std::string& b = steps_->buf;
  b += std::to_string(w.step);
  for (double t : {w.align_start_s, w.rotate_start_s, w.rotate_end_s, w.dwell_end_s}) {
    b.push_back(',');
    append_double(b, t);
  }
  b.push_back('\n');
}

void RunWriter::open_static() {
  if (!static_) static_ = std::make_unique<File>(dir_ / "static.csv", "start_s,end_s");
}

void RunWriter::append_static(const StaticWindow& w) {
  open_static();
  std::string& b = static_->buf;
  append_double(b, w.start_s);
  b.push_back(',');
  append_double(b, w.end_s);
  b.push_back('\n');
}

void RunWriter::append_frame(uint64_t t_us, const proto::CanFrame& f) {
  if (!capture_) return;
  proto::candump::append_line(capture_->buf, t_us, info_.capture_interface, f);
  capture_->maybe_flush();
}

void RunWriter::set_capture_tick_offset(uint64_t ticks) {
  info_.capture_tick_offset = ticks;
  info_.capture_tick_offset_known = true;
  write_file_atomic(dir_ / "run.json", run_json_text(info_, write_gravity_, write_earth_rate_));
}

void RunWriter::open_temperature() {
  if (!temperature_) temperature_ = std::make_unique<File>(dir_ / "temperature.csv", "t_s,temp_c");
}

void RunWriter::append_temperature(double t_s, double temp_c) {
  if (!temperature_) return;
  std::string& b = temperature_->buf;
  append_double(b, t_s);
  b.push_back(',');
  append_double(b, temp_c);
  b.push_back('\n');
  temperature_->maybe_flush();
}

void RunWriter::open_imu_status() {
  if (!imu_status_)
    imu_status_ = std::make_unique<File>(dir_ / "imu_status.csv", "start_s,end_s,status,samples");
}

void RunWriter::append_imu_status(const ImuStatusRun& r) {
  if (!imu_status_) return;
  std::string& b = imu_status_->buf;
  append_double(b, r.start_s);
  b.push_back(',');
  append_double(b, r.end_s);
  char n[48];
  const int len = std::snprintf(n, sizeof n, ",%u,%llu\n", r.status,
                                static_cast<unsigned long long>(r.samples));
  b.append(n, static_cast<size_t>(len));
  imu_status_->maybe_flush();
}

void RunWriter::flush() {
  if (capture_) capture_->flush();
  if (imu_status_) imu_status_->flush();
  if (imu_) imu_->flush();
  if (temperature_) temperature_->flush();
  if (table_) table_->flush();
  if (steps_) steps_->flush();
  if (static_) static_->flush();
}

void RunWriter::close() {
  flush();
  imu_.reset();
  table_.reset();
  steps_.reset();
  static_.reset();
  capture_.reset();
  temperature_.reset();
  imu_status_.reset();
}

// ---------------------------------------------------------------- calibration

namespace {
Calibration read_calibration_json(const fs::path& p) {
  const json j = read_json_file(p, " the calibration file");
  const std::string w = p.filename().string();
  if (!j.is_object() || !j.contains("format") || j["format"] != "rig-calibration/1")
    throw InputError(w + ": \"format\" must be \"rig-calibration/1\"");
  Calibration c;
  if (j.contains("method")) {
    if (!j["method"].is_string())
      throw InputError(w + ": \"method\" must be a string such as \"systematic\"");
    c.method = j["method"].get<std::string>();
  }
  if (j.contains("forced")) {
    if (!j["forced"].is_boolean()) throw InputError(w + ": \"forced\" must be true or false");
    c.forced = j["forced"].get<bool>();
  }
  if (j.contains("reason")) {
    if (!j["reason"].is_string()) throw InputError(w + ": \"reason\" must be a string");
    c.reason = j["reason"].get<std::string>();
  }
  if (!j.contains("parameters") || !j["parameters"].is_object())
    throw InputError(w + ": missing object \"parameters\" with the 21 errors");
  for (int i = 0; i < kNumParams; ++i) {
    const std::string name(kParamNames[i]);
    c.parameters.k[i] = json_number(j["parameters"], name.c_str(), w + ": parameters");
  }
  if (j.contains("sigma") && j["sigma"].is_object()) {
    c.has_sigma = true;
    for (int i = 0; i < kNumParams; ++i) {
      const std::string name(kParamNames[i]);
      c.sigma[i] = json_number(j["sigma"], name.c_str(), w + ": sigma");
    }
  }
  if (j.contains("terms")) {
    if (!j["terms"].is_string())
      throw InputError(w + ": \"terms\" must be a string such as \"core+Ka2\"");
    c.terms = TermSet::parse(j["terms"].get<std::string>(), w + ": terms");
  }
  // Extended terms: required when the set holds them, read when present.
  for (int i = kNumParams; i < kNumTerms; ++i) {
    const std::string name(kTermNames[i]);
    if (c.terms.contains(i) || j["parameters"].contains(name))
      c.extended[i] = json_number(j["parameters"], name.c_str(), w + ": parameters");
    if (c.has_sigma && (c.terms.contains(i) || j["sigma"].contains(name)))
      c.extended_sigma[i] = json_number(j["sigma"], name.c_str(), w + ": sigma");
  }
  if (j.contains("covariance")) {
    const json& cv = j["covariance"];
    const std::string where = w + ": covariance";
    if (!cv.is_object() || !cv.contains("names") || !cv["names"].is_array() ||
        !cv.contains("matrix") || !cv["matrix"].is_array())
      throw InputError(where + " must be an object {\"names\": [...], \"matrix\": [[...], ...]}");
    for (const json& n : cv["names"]) {
      if (!n.is_string() || !term_index(n.get<std::string>()))
        throw InputError(where + ".names: " + n.dump() +
                         " is not a term name (dKax ... Bgz, Ka2x ... Ggzz)");
      c.covariance_names.push_back(n.get<std::string>());
    }
    const size_t m = c.covariance_names.size();
    if (cv["matrix"].size() != m)
      throw InputError(where + ".matrix has " + std::to_string(cv["matrix"].size()) + " rows for " +
                       std::to_string(m) + " names; it must be square");
    c.covariance.resize(static_cast<int>(m), static_cast<int>(m));
    for (size_t r = 0; r < m; ++r) {
      const json& row = cv["matrix"][r];
      if (!row.is_array() || row.size() != m)
        throw InputError(where + ".matrix row " + std::to_string(r + 1) + " must hold " +
                         std::to_string(m) + " numbers");
      for (size_t k = 0; k < m; ++k) {
        if (!row[k].is_number() || !std::isfinite(row[k].get<double>()))
          throw InputError(where + ".matrix row " + std::to_string(r + 1) +
                           " must hold finite numbers");
        c.covariance(static_cast<int>(r), static_cast<int>(k)) = row[k].get<double>();
      }
    }
  }
  return c;
}
}  // namespace

Calibration read_calibration(const fs::path& p) {
  try {
    return read_calibration_json(p);
  } catch (const json::exception& e) {  // a type error this reader did not check for
    throw InputError(p.filename().string() + ": " + json_error_text(e) +
                     "; fix the calibration file");
  }
}

namespace {
json calibration_json(const Calibration& c, const std::string& extra) {
  json j = {{"format", "rig-calibration/1"}, {"method", c.method}};
  json params = json::object(), sigma = json::object();
  for (int i = 0; i < kNumParams; ++i) {
    params[std::string(kParamNames[i])] = c.parameters.k[i];
    sigma[std::string(kParamNames[i])] = c.sigma[i];
  }
  for (int i = kNumParams; i < kNumTerms; ++i)
    if (c.terms.contains(i) || c.extended[i] != 0.0) {
      params[std::string(kTermNames[i])] = c.extended[i];
      sigma[std::string(kTermNames[i])] = c.extended_sigma[i];
    }
  j["parameters"] = params;
  j["sigma"] = sigma;
  if (!c.terms.is_core()) j["terms"] = c.terms.str();
  if (c.covariance.size() > 0) {
    json rows = json::array();
    for (int r = 0; r < c.covariance.rows(); ++r) {
      json row = json::array();
      for (int k = 0; k < c.covariance.cols(); ++k) row.push_back(c.covariance(r, k));
      rows.push_back(row);
    }
    j["covariance"] = {{"names", c.covariance_names}, {"matrix", rows}};
  }
  if (c.forced) {
    j["forced"] = true;
    j["reason"] = c.reason;
  }
  if (!extra.empty()) {
    json e = json::parse(extra);
    for (auto it = e.begin(); it != e.end(); ++it)
      if (!j.contains(it.key())) j[it.key()] = it.value();
  }
  return j;
}
}  // namespace

std::string calibration_json_text(const Calibration& c, const std::string& extra) {
  return calibration_json(c, extra).dump();
}

void write_calibration(const fs::path& file, const Calibration& c, const std::string& extra) {
  write_file_atomic(file, calibration_json(c, extra).dump(2) + "\n");
}

}  // namespace rig
