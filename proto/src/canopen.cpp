#include "rig/proto/canopen.h"

#include <cstdio>
#include <stdexcept>

namespace rig::proto::canopen {

namespace {
CanFrame frame(uint32_t id, uint8_t len) {
  CanFrame f;
  f.id = id;
  f.len = len;
  return f;
}
std::string hex(uint32_t v, int digits) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%0*X", digits, v);
  return b;
}
}  // namespace

const char* nmt_state_name(NmtState s) {
  switch (s) {
    case NmtState::boot_up:
      return "boot-up";
    case NmtState::stopped:
      return "stopped";
    case NmtState::operational:
      return "operational";
    case NmtState::pre_operational:
      return "pre-operational";
  }
  return "unknown";
}

CanFrame nmt_frame(NmtCommand c, uint8_t node) {
  CanFrame f = frame(kCobNmt, 2);
  f.data[0] = static_cast<uint8_t>(c);
  f.data[1] = node;
  return f;
}

CanFrame sync_frame() {
  return frame(kCobSync, 0);
}

CanFrame heartbeat_frame(uint8_t node, NmtState s) {
  CanFrame f = frame(kCobHeartbeat + node, 1);
  f.data[0] = static_cast<uint8_t>(s);
  return f;
}

// ---- SDO --------------------------------------------------------------------------
// Initiate command bytes (CiA 301 7.2.4.3): ccs/scs in bits 5..7, n (unused
// bytes) in bits 2..3, e (expedited) bit 1, s (size indicated) bit 0.
namespace {
constexpr uint8_t kCcsDownload = 1u << 5, kCcsUpload = 2u << 5, kScsUpload = 2u << 5,
                  kScsDownload = 3u << 5, kCsAbort = 4u << 5;
constexpr uint8_t kExpedited = 0x02, kSizeIndicated = 0x01;

void put_mux(CanFrame& f, uint16_t index, uint8_t sub) {
  f.data[1] = static_cast<uint8_t>(index);
  f.data[2] = static_cast<uint8_t>(index >> 8);
  f.data[3] = sub;
}
uint16_t get_index(const CanFrame& f) {
  return static_cast<uint16_t>(f.data[1] | (f.data[2] << 8));
}
// An expedited transfer carries 1..4 bytes in data[4..7]; anything else is a
// caller's bug that would write past the frame.
void check_expedited_size(const char* what, uint8_t size) {
  if (size < 1 || size > 4)
    throw std::invalid_argument(std::string(what) + ": expedited SDO size " + std::to_string(size) +
                                " bytes; use 1, 2, 3 or 4");
}
uint8_t expedited_cmd(uint8_t cs, uint8_t size) {
  return static_cast<uint8_t>(cs | ((4 - size) << 2) | kExpedited | kSizeIndicated);
}
}  // namespace

CanFrame sdo_upload_request(uint8_t node, uint16_t index, uint8_t sub) {
  CanFrame f = frame(kCobSdoRx + node, 8);
  f.data[0] = kCcsUpload;
  put_mux(f, index, sub);
  return f;
}

CanFrame sdo_download_request(uint8_t node, uint16_t index, uint8_t sub, uint32_t value,
                              uint8_t size) {
  check_expedited_size("sdo_download_request", size);
  CanFrame f = frame(kCobSdoRx + node, 8);
  f.data[0] = expedited_cmd(kCcsDownload, size);
  put_mux(f, index, sub);
  put_le(&f.data[4], value, size);
  return f;
}

bool parse_sdo_request(const CanFrame& f, SdoRequest& out) {
  if (f.len != 8) return false;
  const uint8_t cs = f.data[0] & 0xE0;
  out.index = get_index(f);
  out.sub = f.data[3];
  if (cs == kCcsUpload) {
    out.kind = SdoRequest::Kind::upload;
    return true;
  }
  if (cs == kCcsDownload && (f.data[0] & kExpedited)) {
    out.kind = SdoRequest::Kind::download;
    out.size = (f.data[0] & kSizeIndicated) ? static_cast<uint8_t>(4 - ((f.data[0] >> 2) & 3)) : 4;
    out.value = get_le(&f.data[4], out.size);
    return true;
  }
  return false;
}

CanFrame sdo_upload_response(uint8_t node, uint16_t index, uint8_t sub, uint32_t value,
                             uint8_t size) {
  check_expedited_size("sdo_upload_response", size);
  CanFrame f = frame(kCobSdoTx + node, 8);
  f.data[0] = expedited_cmd(kScsUpload, size);
  put_mux(f, index, sub);
  put_le(&f.data[4], value, size);
  return f;
}

CanFrame sdo_download_response(uint8_t node, uint16_t index, uint8_t sub) {
  CanFrame f = frame(kCobSdoTx + node, 8);
  f.data[0] = kScsDownload;
  put_mux(f, index, sub);
  return f;
}

CanFrame sdo_abort(uint8_t node, uint16_t index, uint8_t sub, uint32_t code, bool from_server) {
  CanFrame f = frame((from_server ? kCobSdoTx : kCobSdoRx) + node, 8);
  f.data[0] = kCsAbort;
  put_mux(f, index, sub);
  put_le(&f.data[4], code, 4);
  return f;
}

std::optional<SdoResponse> parse_sdo_response(const CanFrame& f) {
  if (f.len != 8) return std::nullopt;
  SdoResponse r;
  r.index = get_index(f);
  r.sub = f.data[3];
  const uint8_t cs = f.data[0] & 0xE0;
  if (cs == kCsAbort) {
    r.kind = SdoResponse::Kind::abort;
    r.abort_code = get_le(&f.data[4], 4);
    return r;
  }
  if (cs == kScsDownload) {
    r.kind = SdoResponse::Kind::download_ack;
    return r;
  }
  if (cs == kScsUpload && (f.data[0] & kExpedited)) {
    r.kind = SdoResponse::Kind::upload;
    r.size = (f.data[0] & kSizeIndicated) ? static_cast<uint8_t>(4 - ((f.data[0] >> 2) & 3)) : 0;
    r.value = get_le(&f.data[4], r.size ? r.size : 4);
    return r;
  }
  return std::nullopt;  // segmented transfers are not part of this subset
}

std::string sdo_abort_text(uint32_t code) {
  static constexpr struct {
    uint32_t code;
    const char* text;
  } kTexts[] = {
      {0x05030000, "toggle bit not alternated"},
      {0x05040000, "SDO protocol timed out"},
      {0x05040001, "command specifier not valid or unknown"},
      {0x05040005, "out of memory"},
      {0x06010000, "unsupported access to an object"},
      {0x06010001, "attempt to read a write-only object"},
      {0x06010002, "attempt to write a read-only object"},
      {0x06020000, "object does not exist in the object dictionary"},
      {0x06040041, "object cannot be mapped to the PDO"},
      {0x06040042, "mapped objects would exceed the PDO length"},
      {0x06040043, "general parameter incompatibility"},
      {0x06040047, "general internal incompatibility in the device"},
      {0x06060000, "access failed due to a hardware error"},
      {0x06070010, "data type or length of service parameter does not match"},
      {0x06070012, "length of service parameter too high"},
      {0x06070013, "length of service parameter too low"},
      {0x06090011, "sub-index does not exist"},
      {0x06090030, "invalid value for parameter"},
      {0x06090031, "value of parameter written too high"},
      {0x06090032, "value of parameter written too low"},
      {0x06090036, "maximum value is less than minimum value"},
      {0x060A0023, "resource not available: SDO connection"},
      {0x08000000, "general error"},
      {0x08000020, "data cannot be transferred or stored to the application"},
      {0x08000021, "data cannot be transferred or stored because of local control"},
      {0x08000022, "data cannot be transferred or stored in the present device state"},
      {0x08000023, "no object dictionary present"},
      {0x08000024, "no data available"},
  };
  for (const auto& t : kTexts)
    if (t.code == code) return hex(code, 8) + " " + t.text;
  return hex(code, 8) + " unknown abort code";
}

// ---- EMCY ---------------------------------------------------------------------------
CanFrame emcy_frame(uint8_t node, const Emcy& e) {
  CanFrame f = frame(kCobEmcy + node, 8);
  put_le(&f.data[0], e.error_code, 2);
  f.data[2] = e.error_register;
  for (int i = 0; i < 5; ++i) f.data[3 + i] = e.vendor[i];
  return f;
}

bool parse_emcy(const CanFrame& f, Emcy& out) {
  if (f.len != 8) return false;
  out.error_code = static_cast<uint16_t>(get_le(&f.data[0], 2));
  out.error_register = f.data[2];
  for (int i = 0; i < 5; ++i) out.vendor[i] = f.data[3 + i];
  return true;
}

std::string emcy_text(uint16_t code) {
  static constexpr struct {
    uint16_t code, mask;
    const char* text;
  } kTexts[] = {
      // exact codes first, then the classes (CiA 301 Table 21, CiA 402 Annex)
      {0x0000, 0xFFFF, "error reset or no error"},
      {0x2310, 0xFFFF, "continuous over-current (drive output)"},
      {0x2320, 0xFFFF, "short circuit or earth leakage (drive output)"},
      {0x3210, 0xFFFF, "DC link over-voltage"},
      {0x3220, 0xFFFF, "DC link under-voltage"},
      {0x4210, 0xFFFF, "excess temperature (device)"},
      {0x4310, 0xFFFF, "excess temperature (drive)"},
      {0x5441, 0xFFFF, "drive disabled by its enable input (e-stop chain)"},
      {0x7305, 0xFFFF, "incremental sensor 1 fault (encoder)"},
      {0x8110, 0xFFFF, "CAN overrun (objects lost)"},
      {0x8120, 0xFFFF, "CAN in error passive mode"},
      {0x8130, 0xFFFF, "life guard or heartbeat error (lost the master's heartbeat)"},
      {0x8140, 0xFFFF, "recovered from bus off"},
      {0x8611, 0xFFFF, "following error (position error too large)"},
      {0x8612, 0xFFFF, "reference limit"},
      {0xFF10, 0xFFFF, "software position limit reached (vendor)"},
      {0x1000, 0xFF00, "generic error"},
      {0x2000, 0xF000, "current"},
      {0x3000, 0xF000, "voltage"},
      {0x4000, 0xF000, "temperature"},
      {0x5000, 0xF000, "device hardware"},
      {0x6000, 0xF000, "device software"},
      {0x7000, 0xF000, "additional modules"},
      {0x8100, 0xFF00, "communication"},
      {0x8000, 0xF000, "monitoring"},
      {0x9000, 0xFF00, "external error"},
      {0xF000, 0xFF00, "additional functions"},
      {0xFF00, 0xFF00, "device specific"},
  };
  for (const auto& t : kTexts)
    if ((code & t.mask) == t.code) return hex(code, 4) + " " + t.text;
  return hex(code, 4) + " unknown error code";
}

// ---- CiA 402 ---------------------------------------------------------------------------
DriveState drive_state(uint16_t sw) {
  if ((sw & 0x4F) == 0x00) return DriveState::not_ready_to_switch_on;
  if ((sw & 0x4F) == 0x40) return DriveState::switch_on_disabled;
  if ((sw & 0x6F) == 0x21) return DriveState::ready_to_switch_on;
  if ((sw & 0x6F) == 0x23) return DriveState::switched_on;
  if ((sw & 0x6F) == 0x27) return DriveState::operation_enabled;
  if ((sw & 0x6F) == 0x07) return DriveState::quick_stop_active;
  if ((sw & 0x4F) == 0x0F) return DriveState::fault_reaction_active;
  if ((sw & 0x4F) == 0x08) return DriveState::fault;
  return DriveState::not_ready_to_switch_on;
}

uint16_t statusword_bits(DriveState s) {
  switch (s) {
    case DriveState::not_ready_to_switch_on:
      return 0x0000;
    case DriveState::switch_on_disabled:
      return 0x0040 | kSwVoltageEnabled;
    case DriveState::ready_to_switch_on:
      return 0x0021 | kSwVoltageEnabled;
    case DriveState::switched_on:
      return 0x0023 | kSwVoltageEnabled;
    case DriveState::operation_enabled:
      return 0x0027 | kSwVoltageEnabled;
    case DriveState::quick_stop_active:
      return 0x0007 | kSwVoltageEnabled;
    case DriveState::fault_reaction_active:
      return 0x000F | kSwVoltageEnabled;
    case DriveState::fault:
      return 0x0008 | kSwVoltageEnabled;
  }
  return 0;
}

const char* drive_state_name(DriveState s) {
  switch (s) {
    case DriveState::not_ready_to_switch_on:
      return "not ready to switch on";
    case DriveState::switch_on_disabled:
      return "switch on disabled";
    case DriveState::ready_to_switch_on:
      return "ready to switch on";
    case DriveState::switched_on:
      return "switched on";
    case DriveState::operation_enabled:
      return "operation enabled";
    case DriveState::quick_stop_active:
      return "quick stop active";
    case DriveState::fault_reaction_active:
      return "fault reaction active";
    case DriveState::fault:
      return "fault";
  }
  return "?";
}

DriveState next_drive_state(DriveState s, uint16_t cw, bool fault_reset_edge) {
  using S = DriveState;
  const bool disable_voltage = (cw & 0x02) == 0;
  const bool quick_stop = !disable_voltage && (cw & 0x04) == 0;
  const bool shutdown = (cw & 0x07) == 0x06;
  const bool switch_on = (cw & 0x0F) == 0x07;
  const bool enable_op = (cw & 0x0F) == 0x0F;
  switch (s) {
    case S::fault:
      return fault_reset_edge ? S::switch_on_disabled : s;  // 15
    case S::fault_reaction_active:
    case S::not_ready_to_switch_on:
      return s;
    case S::switch_on_disabled:
      return shutdown ? S::ready_to_switch_on : s;  // 2
    case S::ready_to_switch_on:
      if (disable_voltage || quick_stop) return S::switch_on_disabled;  // 7
      if (enable_op) return S::operation_enabled;                       // 3 + 4
      if (switch_on) return S::switched_on;                             // 3
      return s;
    case S::switched_on:
      if (disable_voltage || quick_stop) return S::switch_on_disabled;  // 10
      if (shutdown) return S::ready_to_switch_on;                       // 6
      if (enable_op) return S::operation_enabled;                       // 4
      return s;
    case S::operation_enabled:
      if (disable_voltage) return S::switch_on_disabled;  // 9
      if (quick_stop) return S::quick_stop_active;        // 11
      if (shutdown) return S::ready_to_switch_on;         // 8
      if (switch_on) return S::switched_on;               // 5
      return s;
    case S::quick_stop_active:
      if (disable_voltage) return S::switch_on_disabled;  // 12
      if (enable_op) return S::operation_enabled;         // 16
      return s;
  }
  return s;
}

}  // namespace rig::proto::canopen
