// libFuzzer harness: CANopen frames (rig/proto/canopen.h) as a hostile
// drive sends them: SDO requests and responses, EMCY, NMT states and CiA 402
// statuswords, and their texts. Input: records of 10 bytes [len, size, 8 data
// bytes]. Whatever parses must encode back to the same values, and the SDO
// encoders must refuse a size outside 1..4 instead of writing past the frame.
#include <cstdint>
#include <stdexcept>

#include "fuzz_check.h"
#include "rig/proto/canopen.h"

using namespace rig::proto;
using namespace rig::proto::canopen;

namespace {
void one_frame(const CanFrame& f, uint8_t size) {
  const uint8_t node = static_cast<uint8_t>(1 + f.data[4] % kMaxNode);
  SdoRequest q;
  if (parse_sdo_request(f, q)) {
    FUZZ_CHECK(q.kind == SdoRequest::Kind::upload || (q.size >= 1 && q.size <= 4));
    if (q.kind == SdoRequest::Kind::download) {
      SdoRequest back;
      FUZZ_CHECK(
          parse_sdo_request(sdo_download_request(node, q.index, q.sub, q.value, q.size), back));
      FUZZ_CHECK(back.kind == q.kind && back.index == q.index && back.sub == q.sub &&
                 back.size == q.size && back.value == q.value);
    }
  }
  if (const auto r = parse_sdo_response(f)) {
    FUZZ_CHECK(r->size <= 4);
    if (r->kind == SdoResponse::Kind::abort) {
      FUZZ_CHECK(!sdo_abort_text(r->abort_code).empty());
      const auto back = parse_sdo_response(sdo_abort(node, r->index, r->sub, r->abort_code));
      FUZZ_CHECK(back && back->abort_code == r->abort_code && back->index == r->index);
    } else if (r->kind == SdoResponse::Kind::upload && r->size > 0) {
      const auto back =
          parse_sdo_response(sdo_upload_response(node, r->index, r->sub, r->value, r->size));
      FUZZ_CHECK(back && back->value == r->value && back->size == r->size && back->sub == r->sub);
    }
  }
  Emcy e;
  if (parse_emcy(f, e)) {
    FUZZ_CHECK(!emcy_text(e.error_code).empty());
    Emcy back;
    FUZZ_CHECK(parse_emcy(emcy_frame(node, e), back) && back.error_code == e.error_code &&
               back.error_register == e.error_register);
  }
  FUZZ_CHECK(nmt_state_name(static_cast<NmtState>(f.data[0])) != nullptr);
  const uint16_t sw = static_cast<uint16_t>(get_le(&f.data[0], 2));
  const DriveState s = drive_state(sw);
  FUZZ_CHECK(drive_state_name(s) != nullptr);
  FUZZ_CHECK(drive_state(statusword_bits(s)) == s);
  const DriveState n =
      next_drive_state(s, static_cast<uint16_t>(get_le(&f.data[2], 2)), (f.data[4] & 1) != 0);
  FUZZ_CHECK(drive_state_name(n) != nullptr);

  // The encoders, with a size as a caller might pass it.
  const bool valid = size >= 1 && size <= 4;
  bool threw = false;
  try {
    (void)sdo_download_request(node, 0x6040, 0, get_le(&f.data[4], 4), size);
    (void)sdo_upload_response(node, 0x6041, 0, get_le(&f.data[4], 4), size);
  } catch (const std::invalid_argument&) {
    threw = true;
  }
  FUZZ_CHECK(threw == !valid);
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  for (size_t i = 0; i + 10 <= size; i += 10) {
    CanFrame f;
    f.id = kCobSdoTx + 1;
    f.len = static_cast<uint8_t>(data[i] % 9);
    for (int k = 0; k < 8; ++k) f.data[k] = data[i + 2 + k];
    one_frame(f, data[i + 1]);
  }
  return 0;
}
