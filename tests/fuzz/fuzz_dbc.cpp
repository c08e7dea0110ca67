// libFuzzer harness: DBC files (rig/proto/dbc.h) as a hostile or broken
// file gives them, then frames decoded with every signal of the parsed
// database. Input: DBC text up to the first NUL byte; after it, records of
// [message index, 64 data bytes]. The parser must either return a database
// or throw rig::InputError "FILE:LINE: ..."; a compiled signal must decode
// any frame of its message's size to a value inside its own range. When
// proto/imu-map.toml (embedded below) resolves against the fuzzed database
// (a mutated imu.dbc), the frames also go through a DbcStreamDecoder.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <string_view>

#include "fuzz_check.h"
#include "rig/base/input_error.h"
#include "rig/proto/dbc.h"
#include "rig/proto/imu_dbc.h"

using namespace rig::proto::dbc;

static const char kOurMap[] = R"(format = "rig-imu-map/1"
quantity = "increments"
messages = ["IMU_DTHETA_XY", "IMU_DTHETA_Z_DV_X", "IMU_DV_YZ", "IMU_SAMPLE"]
[gyro]
x = "IMU_DTHETA_XY.dtheta_x"
y = "IMU_DTHETA_XY.dtheta_y"
z = "IMU_DTHETA_Z_DV_X.dtheta_z"
[accel]
x = "IMU_DTHETA_Z_DV_X.dv_x"
y = "IMU_DV_YZ.dv_y"
z = "IMU_DV_YZ.dv_z"
[counter]
signal = "IMU_SAMPLE.counter"
[time]
signal = "IMU_SAMPLE.time_us"
[status]
signal = "IMU_SAMPLE.status"
[temperature]
signal = "IMU_HEALTH.temperature"
)";

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto* text = reinterpret_cast<const char*>(data);
  const size_t nul = std::string_view(text, size).find('\0');
  const size_t text_len = nul == std::string_view::npos ? size : nul;
  Database db;
  try {
    db = parse_dbc(std::string_view(text, text_len), "f.dbc");
  } catch (const rig::InputError& e) {
    FUZZ_CHECK(std::string_view(e.what()).starts_with("f.dbc:"));
    return 0;
  }
  if (db.messages.empty()) return 0;
  struct Entry {
    const Message* m;
    CompiledSignal c;
  };
  std::vector<Entry> sigs;
  for (const auto& m : db.messages) {
    FUZZ_CHECK(m.size <= kMaxMessageBytes);
    FUZZ_CHECK(m.extended ? m.id <= 0x1FFFFFFFu : m.id <= 0x7FFu);
    for (const auto& s : m.signals) {
      try {
        sigs.push_back({&m, compile_signal(db, m, s)});
      } catch (const rig::InputError& e) {
        FUZZ_CHECK(std::string_view(e.what()).starts_with("f.dbc:"));
      }
    }
  }
  std::unique_ptr<rig::proto::imu::DbcStreamDecoder> imu;
  try {
    imu = std::make_unique<rig::proto::imu::DbcStreamDecoder>(
        rig::proto::imu::parse_imu_map(kOurMap, "m.toml", db));
  } catch (const rig::InputError& e) {
    FUZZ_CHECK(std::string_view(e.what()).starts_with("m.toml:") ||
               std::string_view(e.what()).starts_with("f.dbc:"));
  }
  uint64_t frames = 0;
  size_t pos = nul == std::string_view::npos ? size : nul + 1;
  for (; pos + 65 <= size; pos += 65) {
    const Message& m = db.messages[data[pos] % db.messages.size()];
    const uint8_t* frame = data + pos + 1;  // 64 bytes: any message size fits
    if (imu) {
      rig::proto::imu::Reading r;
      ++frames;
      // the selector's high bits: a wrong length now and then
      const size_t len = data[pos] & 0x80 ? data[pos] % 65 : m.size;
      if (imu->push(m.id, m.extended, false, frame, len, r) == rig::proto::imu::FrameEvent::sample)
        FUZZ_CHECK(std::isfinite(r.t_s));
      FUZZ_CHECK(imu->counters().frames == frames);
    }
    for (const auto& e : sigs) {
      if (e.m != &m) continue;
      FUZZ_CHECK(static_cast<size_t>(e.c.field.first_byte) + e.c.field.nbytes <= m.size);
      (void)e.c.present(frame);
      const double v = e.c.physical(frame);
      if (e.c.type == ValueType::integer && std::isfinite(v)) {
        const double lo = e.c.physical_min(), hi = e.c.physical_max();
        const double tol = 1e-9 * std::max({1.0, std::fabs(lo), std::fabs(hi)});
        FUZZ_CHECK(v >= lo - tol && v <= hi + tol);
      }
    }
  }
  return 0;
}
