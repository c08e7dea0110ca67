// libFuzzer harness: the turntable's Modbus registers (rig/proto/modbus_map.h,
// word_codec.h) as a malicious slave would fill them: the identification
// block, the global status block and the three axis blocks the driver polls,
// decoded with the same public functions the driver uses (multi-register
// values in either word order, angle counts, status bits and fault texts).
// The driver's own poll() decode is inline in drivers/src/modbus_turntable.cpp
// and talks to libmodbus; this harness covers the register decoding it calls.
#include <cmath>
#include <cstdint>
#include <cstring>

#include "fuzz_check.h"
#include "rig/proto/modbus_map.h"
#include "rig/proto/word_codec.h"

namespace mb = rig::proto::mb;
using rig::proto::WordOrder;

namespace {
constexpr size_t kIdRegs = 8;
constexpr size_t kGlobalRegs = mb::kGlobalEnd - mb::kRegEstop;
constexpr size_t kAxisRegs = mb::kAxReadEnd - mb::kAxActualPos;
constexpr size_t kRegs = kIdRegs + kGlobalRegs + 3 * kAxisRegs;

void round_trips(const uint16_t* r, WordOrder o) {
  uint16_t back[4];
  rig::proto::put_u32(back, rig::proto::get_u32(r, o), o);
  FUZZ_CHECK(std::memcmp(back, r, 2 * sizeof(uint16_t)) == 0);
  rig::proto::put_f32(back, rig::proto::get_f32(r, o), o);  // NaN payloads survive too
  FUZZ_CHECK(std::memcmp(back, r, 2 * sizeof(uint16_t)) == 0);
  rig::proto::put_u64(back, rig::proto::get_u64(r, o), o);
  FUZZ_CHECK(std::memcmp(back, r, 4 * sizeof(uint16_t)) == 0);
  rig::proto::put_i64(back, rig::proto::get_i64(r, o), o);
  FUZZ_CHECK(std::memcmp(back, r, 4 * sizeof(uint16_t)) == 0);
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1 + 2 * kRegs) return 0;
  const WordOrder o = (data[0] & 1) ? WordOrder::low_first : WordOrder::high_first;
  uint16_t regs[kRegs];
  for (size_t i = 0; i < kRegs; ++i)  // registers are big-endian on the wire
    regs[i] = static_cast<uint16_t>(data[1 + 2 * i] << 8 | data[2 + 2 * i]);
  const uint16_t* id = regs;
  const uint16_t* g = regs + kIdRegs;
  const uint16_t* ax = g + kGlobalRegs;

  // identification, as connect() checks it
  const uint32_t probe = rig::proto::get_u32(id + mb::kRegWordOrderProbe, o);
  const WordOrder other = o == WordOrder::high_first ? WordOrder::low_first : WordOrder::high_first;
  if (probe == mb::kWordOrderProbe)
    FUZZ_CHECK(rig::proto::get_u32(id + mb::kRegWordOrderProbe, other) != mb::kWordOrderProbe);
  FUZZ_CHECK(rig::proto::parse_word_order(rig::proto::word_order_name(o)) == o);

  // global block
  const uint64_t t_us = rig::proto::get_u64(g + (mb::kRegTableTimeUs - mb::kRegEstop), o);
  FUZZ_CHECK(std::isfinite(static_cast<double>(t_us) * 1e-6));
  round_trips(g + (mb::kRegTableTimeUs - mb::kRegEstop), o);

  // axis blocks
  for (int i = 0; i < 3; ++i) {
    const uint16_t* r = ax + i * kAxisRegs;
    auto R = [&](uint16_t reg) { return r + (reg - mb::kAxActualPos); };
    const int64_t counts = rig::proto::get_i64(R(mb::kAxActualPos), o);
    const double angle_rad = mb::angle_rad_from_counts(counts);
    FUZZ_CHECK(std::isfinite(angle_rad));
    if (counts > -(int64_t{1} << 48) && counts < (int64_t{1} << 48))  // 65536 turns
      FUZZ_CHECK(mb::angle_counts_from_rad(angle_rad) == counts);
    round_trips(R(mb::kAxActualPos), o);
    round_trips(R(mb::kAxActualRate), o);
    (void)rig::proto::get_f32(R(mb::kAxActualRate), o);  // any bits, NaN and inf included
    FUZZ_CHECK(!mb::axis_status_text(*R(mb::kAxStatus)).empty());
    FUZZ_CHECK(!mb::fault_code_name(*R(mb::kAxFaultCode)).empty());
  }
  return 0;
}
