// The SCPI turntable command tree (proto/scpi-turntable.md) as code: the
// master's program units and lines, the strict parsers of the table's
// replies (numbers, *IDN?, :SYSTEM:ERROR? entries, :READ:AXIS?,
// :SYSTEM:SAFETY?), and the table's side of a line (units, headers with
// SCPI short forms, parameters). No I/O. Degrees on the wire.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace rig::proto::scpi {

/// What a table declares in the firmware field of its *IDN? reply.
inline constexpr std::string_view kProtocolToken = "rig-scpi-turntable/1";
/// Longest line either side sends or accepts, terminator excluded.
inline constexpr size_t kMaxLine = 1024;

/// A reply (or, table side, a line) that breaks the grammar.
struct ParseError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

enum class Mode { off, position, rate };
/// "POS", "RATE", "OFF": the mode as :READ:AXIS? reports it.
std::string_view mode_word(Mode m);
/// The header keyword of :MODE: and :LIMIT: ("POSITION", "RATE", "OFF").
std::string_view mode_keyword(Mode m);

/// Status bits of :READ:AXIS? (same meaning as the Modbus map's, plus 6).
enum StatusBit : unsigned {
  kStInPosition = 1u << 0,
  kStMoving = 1u << 1,
  kStAtRate = 1u << 2,
  kStHomed = 1u << 3,
  kStLimit = 1u << 4,
  kStFault = 1u << 5,
  kStInterlockClosed = 1u << 6,  ///< the axis' servo interlock is closed (armed)
};
/// Fault codes of :READ:AXIS?; >= 100 vendor faults.
enum FaultCode : unsigned {
  kFaultNone = 0,
  kFaultEstop = 1,
  kFaultDoorInterlock = 2,
  kFaultWatchdog = 3,
  kFaultDrive = 4,
  kFaultFollowingError = 5,
  kFaultLimit = 6,
};
/// Error-queue codes the table uses (SCPI standard negatives, ours positive).
enum ErrorCode : int {
  kErrNone = 0,
  kErrCommand = -100,
  kErrSyntax = -102,
  kErrParameterNotAllowed = -108,
  kErrMissingParameter = -109,
  kErrUndefinedHeader = -113,
  kErrExecution = -200,
  kErrSettingsConflict = -221,
  kErrDataOutOfRange = -222,
  kErrQueueOverflow = -350,
  kErrEstop = 201,
  kErrDoorInterlock = 202,
  kErrWatchdog = 203,
  kErrAxisFault = 204,
  kErrAxisInterlockOpen = 205,
};

// ---- the master's side: program units (no terminator) -------------------
inline constexpr std::string_view kIdentify = "*IDN?";
inline constexpr std::string_view kClearStatus = "*CLS";
inline constexpr std::string_view kErrorQuery = ":SYSTEM:ERROR?";
inline constexpr std::string_view kSafetyQuery = ":SYSTEM:SAFETY?";
inline constexpr std::string_view kTimeQuery = ":SYSTEM:TIME?";
inline constexpr std::string_view kStopAll = ":STOP:ALL";
inline constexpr std::string_view kClearFaults = ":FAULT:CLEAR";

/// Axis index 0 (outer), 1 (middle), 2 (inner) -> its number on the wire (1..3).
inline int axis_number(int axis) {
  return axis + 1;
}
/// A number as rigd writes it: fixed point, 9 decimals ("-12.500000000").
/// Throws std::invalid_argument for a non-finite value.
std::string format_number(double v);
std::string mode_unit(int axis, Mode m);                      ///< ":MODE:POSITION 1"
std::string demand_position_unit(int axis, double deg);       ///< ":DEMAND:POSITION 1,12.5..."
std::string demand_rate_unit(int axis, double deg_s);         ///< ":DEMAND:RATE 1,..."
std::string interlock_unit(int axis, bool close);             ///< ":INTERLOCK:CLOSE 1"
std::string limit_rate_unit(int axis, Mode m, double deg_s);  ///< ":LIMIT:POSITION:RATE 1,v"
std::string limit_acceleration_unit(int axis, Mode m, double deg_s2);  ///< "...:ACCELERATION 1,a"
std::string watchdog_unit(int ms);                                     ///< ":SYSTEM:WATCHDOG 1000"
std::string axis_query(int axis);                                      ///< ":READ:AXIS? 1"
/// Units joined by ';' and terminated by LF: one line.
std::string line(const std::vector<std::string>& units);

// ---- the table's replies (the master parses them strictly) ----------------
/// Splits a reply line (terminator already removed) into its response units
/// at ';' outside double-quoted strings. Throws ParseError.
std::vector<std::string_view> split_units(std::string_view reply);
/// Splits one unit at ',' outside strings; fields keep their quotes.
std::vector<std::string_view> split_fields(std::string_view unit);
/// A decimal number: [+-]digits[.digits][E[+-]digits] (NR1/NR2/NR3), or
/// [+-].digits; nothing else (no spaces, NaN, INF, hex). Throws ParseError.
double parse_number(std::string_view s);
/// A decimal integer (NR1) in [lo, hi]. Throws ParseError.
long parse_integer(std::string_view s, long lo, long hi);
/// A double-quoted string with "" for a quote inside. Throws ParseError.
std::string parse_string(std::string_view s);
/// The SCPI form of a string: quoted, inner quotes doubled.
std::string quote(std::string_view s);

struct ErrorEntry {
  int code = 0;  ///< 0 = no error
  std::string text;
  /// `-113,"Undefined header"`.
  std::string to_string() const;
};
/// `<code>,"<text>"`, code -32768..32767. Throws ParseError.
ErrorEntry parse_error(std::string_view unit);

struct Identity {
  std::string manufacturer, model, serial, firmware;
  /// True when the firmware field carries kProtocolToken as a word.
  bool speaks_protocol() const;
};
/// `MANUFACTURER,MODEL,SERIAL,FIRMWARE`: four fields, none empty except
/// serial, printable ASCII. Throws ParseError.
Identity parse_identity(std::string_view unit);

struct AxisReply {
  double position_deg = 0;  ///< continuous
  double rate_deg_s = 0;
  Mode mode = Mode::off;
  unsigned status = 0;  ///< StatusBit
  unsigned fault = 0;   ///< FaultCode
  std::string fault_text;
};
/// `<position>,<rate>,POS|RATE|OFF,<status 0..255>,<fault 0..65535>,"<text>"`.
/// Throws ParseError naming the field.
AxisReply parse_axis(std::string_view unit);

struct Safety {
  bool estop = false, door_closed = true, watchdog_lapsed = false;
};
/// `<estop 0|1>,<door closed 0|1>,<watchdog lapsed 0|1>`. Throws ParseError.
Safety parse_safety(std::string_view unit);

// ---- the table's side of a line -------------------------------------------
struct ProgramUnit {
  std::vector<std::string> header;  ///< keywords in upper case ("*IDN" is one keyword)
  bool query = false;               ///< header ended in '?'
  std::vector<std::string> params;  ///< trimmed, split at ','
};
/// One unit of a received line (":DEM:POS 1,12.5", "*IDN?"). Throws ParseError
/// (the table answers -102 syntax error).
ProgramUnit parse_unit(std::string_view unit);
/// True when `got` is `long_form` or its SCPI short form (the first four
/// letters, three when the fourth is a vowel), case-insensitively.
bool keyword_matches(std::string_view got, std::string_view long_form);
/// True when the unit's header is `path` (":"-separated long forms,
/// e.g. "DEMAND:POSITION"; "*IDN" for a common command).
bool header_is(const ProgramUnit& u, std::string_view path);

}  // namespace rig::proto::scpi
