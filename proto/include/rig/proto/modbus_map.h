// Turntable Modbus register map, protocol 1.0 (proto/modbus-turntable.md).
// Every register is a holding register (read FC 03, write FC 06/16).
// Multi-register values use rig::proto::WordOrder (word_codec.h).
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>

namespace rig::proto::mb {

// ---- identification (read-only) ---------------------------------------------
inline constexpr uint16_t kRegVendor = 0;      ///< 0x5247 ("RG")
inline constexpr uint16_t kRegModel = 1;       ///< 1 = rig emulator, others vendor's
inline constexpr uint16_t kRegProtoMajor = 2;  ///< 1
inline constexpr uint16_t kRegProtoMinor = 3;  ///< 0
inline constexpr uint16_t kRegAxisCount = 4;   ///< 3
inline constexpr uint16_t kRegAngleBits = 5;   ///< log2(angle counts per revolution) = 32
inline constexpr uint16_t kRegWordOrderProbe =
    6;  ///< 2 regs: u32 kWordOrderProbe in the slave's order

inline constexpr uint16_t kVendorRig = 0x5247;
inline constexpr uint16_t kModelEmulator = 1;
inline constexpr uint16_t kProtoMajor = 1;
inline constexpr uint16_t kProtoMinor = 0;
inline constexpr uint32_t kWordOrderProbe = 0x01020304u;

// ---- global block -----------------------------------------------------------
inline constexpr uint16_t kRegEstop = 16;      ///< RO: 1 = e-stop asserted
inline constexpr uint16_t kRegInterlock = 17;  ///< RO: 1 = interlock closed (safe), 0 = open
inline constexpr uint16_t kRegWatchdogTimeoutMs = 18;  ///< RW: communication watchdog (ms), 0 = off
inline constexpr uint16_t kRegWatchdogRefresh = 19;    ///< RW: any write refreshes the watchdog
inline constexpr uint16_t kRegWatchdogLapsed = 20;     ///< RO: 1 = lapsed (latched; axes stopped)
inline constexpr uint16_t kRegGlobalCommand = 21;      ///< RW: write a GlobalCommand; reads 0
inline constexpr uint16_t kRegGlobalStatus = 22;       ///< RO: GlobalStatusBit set
inline constexpr uint16_t kRegTableTimeUs = 24;        ///< RO: 4 regs, u64 table clock (us)
inline constexpr uint16_t kGlobalEnd = 28;             ///< one past the last global register

enum GlobalCommand : uint16_t {
  kCmdNone = 0,
  kCmdStopAll = 1,      ///< every axis decelerates to rest, mode off
  kCmdClearFaults = 2,  ///< clears axis faults and a lapsed watchdog
};
enum GlobalStatusBit : uint16_t {
  kGlobEstop = 1u << 0,           ///< e-stop asserted
  kGlobInterlockOpen = 1u << 1,   ///< door interlock open
  kGlobWatchdogLapsed = 1u << 2,  ///< communication watchdog lapsed
  kGlobAnyFault = 1u << 3,        ///< some axis has its fault bit
};

// ---- per-axis blocks: base 100 (outer), 200 (middle), 300 (inner) -----------
inline constexpr uint16_t kAxisBase = 100;
inline constexpr uint16_t kAxisStride = 100;
inline constexpr uint16_t kAxisBlockSize = 32;
inline constexpr uint16_t axis_base(int axis) {
  return static_cast<uint16_t>(kAxisBase + kAxisStride * axis);
}

inline constexpr uint16_t kAxMode = 0;         ///< RW: AxisModeCode; a write applies the targets
inline constexpr uint16_t kAxTargetPos = 2;    ///< RW: 4 regs, i64 angle counts (multi-turn)
inline constexpr uint16_t kAxTargetRate = 6;   ///< RW: 2 regs, f32 deg/s (rate mode: signed rate;
                                               ///<     position mode: move speed, magnitude)
inline constexpr uint16_t kAxMaxRate = 8;      ///< RW: 2 regs, f32 deg/s
inline constexpr uint16_t kAxMaxAccel = 10;    ///< RW: 2 regs, f32 deg/s^2
inline constexpr uint16_t kAxCommandEnd = 12;  ///< one past the writable block
inline constexpr uint16_t kAxActualPos = 20;   ///< RO: 4 regs, i64 angle counts (multi-turn)
inline constexpr uint16_t kAxActualRate = 24;  ///< RO: 2 regs, f32 deg/s
inline constexpr uint16_t kAxStatus = 26;      ///< RO: AxisStatusBit set
inline constexpr uint16_t kAxFaultCode = 27;   ///< RO: AxisFaultCode
inline constexpr uint16_t kAxActualMode = 28;  ///< RO: AxisModeCode in force
inline constexpr uint16_t kAxReadEnd = 29;     ///< one past the last readable register

enum AxisModeCode : uint16_t { kModeOff = 0, kModePosition = 1, kModeRate = 2 };

enum AxisStatusBit : uint16_t {
  kStInPosition = 1u << 0,  ///< position mode, at target and at rest
  kStMoving = 1u << 1,      ///< |rate| above the rest threshold
  kStAtRate = 1u << 2,      ///< rate mode, rate within tolerance of the target
  kStHomed = 1u << 3,       ///< reference found; angles are absolute
  kStLimit = 1u << 4,       ///< a travel or rate limit is active
  kStFault = 1u << 5,       ///< see the fault code; cleared by kCmdClearFaults
};

enum AxisFaultCode : uint16_t {
  kFaultNone = 0,
  kFaultEstop = 1,           ///< stopped by the e-stop
  kFaultInterlock = 2,       ///< stopped because the interlock opened
  kFaultWatchdog = 3,        ///< stopped because the watchdog lapsed
  kFaultDrive = 4,           ///< drive / amplifier fault
  kFaultFollowingError = 5,  ///< position error too large
};

std::string fault_code_name(uint16_t code);
std::string axis_status_text(uint16_t bits);

// ---- angle counts: 2^32 per revolution, signed 64 bit, continuous ------------
// One count is 2*pi/2^32 rad = 3.02e-4 arcsec (spec asks 0.1 arcsec or finer).
inline constexpr double kCountsPerRev = 4294967296.0;
inline constexpr double kRadPerCount = 2.0 * std::numbers::pi / kCountsPerRev;

inline int64_t angle_counts_from_rad(double angle_rad) {
  return static_cast<int64_t>(std::llround(angle_rad / kRadPerCount));
}
inline constexpr double angle_rad_from_counts(int64_t counts) {
  return static_cast<double>(counts) * kRadPerCount;
}

}  // namespace rig::proto::mb
