// Calibration plans: positions of the turntable, each followed by
// rotations. The equal-interval plan is computed from the regular
// tetrahedron (paper Eq. 13-15); plan files (TOML) hold user sequences.
// A file format (in rig_proto, namespace rig) shared by the emulator
// (rig_sim), the daemon (rig_daemon) and rigcal plan (rig_calib). See
// sim/README.md "Plans".
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "rig/base/rotation.h"
#include "rig/base/table_axes.h"
#include "rig/base/units.h"

namespace rig {

/// One calibration step's motion: turn `axis` by a signed angle.
struct PlanRotation {
  int axis = base::Axis::outer;
  double angle_rad = 0.5 * kPi;   ///< signed turn (rad); + is the right-handed sense
  double rate_radps = 0.0;        ///< cruise rate (rad/s); 0 = the plan timing's rate
  double accel_radps2 = 0.0;      ///< accel (rad/s^2); 0 = the plan timing's accel
  std::optional<double> dwell_s;  ///< dwell after this rotation (s); absent = the plan timing's
  bool operator==(const PlanRotation&) const = default;
};

/// A position (angles for some axes; absent = stay), its static window and
/// its rotations.
struct PlanPosition {
  std::array<std::optional<double>, base::kNumAxes> angle_rad{};  ///< outer, middle, inner (rad)
  /// Alignment window after the move (s); absent = the plan timing's.
  std::optional<double> align_s;
  /// A noise window (Allan deviation, not a calibration step): the table
  /// holds still this long once in position, before the alignment (s); 0 = none.
  double static_s = 0.0;
  std::vector<PlanRotation> rotations;
  bool operator==(const PlanPosition&) const = default;
};

/// A plan file's own top-level timing keys; absent = the runner's (rigd's
/// or the scenario's [plan]).
struct PlanDefaults {
  std::optional<double> align_s, dwell_s, settle_s;  ///< (s)
  std::optional<double> rate_radps, accel_radps2;    ///< (rad/s, rad/s^2)
  bool operator==(const PlanDefaults&) const = default;
};

struct Plan {
  std::string name;
  PlanDefaults defaults;
  std::vector<PlanPosition> positions;
  int step_count() const {
    int n = 0;
    for (const auto& p : positions) n += static_cast<int>(p.rotations.size());
    return n;
  }
  bool operator==(const Plan&) const = default;
};

/// The longest static window (alignment, dwell, settle) a plan may ask for:
/// a day. Longer is taken for a typo (an emulator asked for 1e16 s runs forever).
inline constexpr double kMaxPlanWindowS = 86400.0;
/// The slowest rotation rate (rad/s): 90 deg take 25 h at it.
inline constexpr double kMinPlanRateRadps = 1e-3 * kDeg;

/// How the plan is run.
struct PlanTiming {
  double align_s = 300.0;            ///< static alignment window after each position move (s)
  double dwell_s = 300.0;            ///< static measurement dwell after each rotation (s)
  double rate_radps = 1.0 * kDeg;    ///< rotation cruise rate (rad/s); paper 1 deg/s
  double accel_radps2 = 5.0 * kDeg;  ///< rotation acceleration (rad/s^2)
  double settle_s = 1.0;             ///< at rest before in position (s), every axis
  bool operator==(const PlanTiming&) const = default;
};

/// A rotation as it is run: every value resolved.
struct TimedRotation {
  int axis = base::Axis::outer;
  double angle_rad = 0;     ///< signed turn (rad)
  double rate_radps = 0;    ///< cruise rate (rad/s)
  double accel_radps2 = 0;  ///< acceleration (rad/s^2)
  double dwell_s = 0;       ///< static dwell after it (s)
};

/// A position as it is run: move there, settle, the static window
/// (static_s > 0), the alignment (align_s; only before rotations), then the
/// rotations, each followed by its dwell.
struct TimedPosition {
  /// outer, middle, inner (rad); absent = stay
  std::array<std::optional<double>, base::kNumAxes> angle_rad{};
  double static_s = 0;  ///< noise window (s); 0 = none
  double align_s = 0;   ///< alignment window (s)
  std::vector<TimedRotation> rotations;
};

/// A plan with every window, rate and acceleration resolved.
struct TimedPlan {
  std::string name;
  PlanTiming timing;  ///< the plan-wide values (the plan's own over the runner's)
  std::vector<TimedPosition> positions;
  int step_count() const {
    int n = 0;
    for (const auto& p : positions) n += static_cast<int>(p.rotations.size());
    return n;
  }
  bool has_static_windows() const {
    for (const auto& p : positions)
      if (p.static_s > 0) return true;
    return false;
  }
};

/// The one place plan values meet the runner's defaults (rigd's or the
/// scenario's [plan], after command-line / start options): a rotation's or
/// position's own value, else the plan file's top-level value, else
/// `defaults`.
TimedPlan timed_plan(const Plan& plan, const PlanTiming& defaults);

/// Middle (alpha) and inner (beta) angles of one tetrahedron position (rad).
struct MiddleInner {
  double alpha_rad = 0.0;
  double beta_rad = 0.0;
};

/// The regular tetrahedron's vertices on the unit sphere, in the paper's order.
std::array<Vec3, 4> tetrahedron_vertices();
/// Both solutions of Eq. (13) [cos b cos a, -sin a, sin b cos a] = m, angles
/// in [0, 2 pi): [0] has cos a >= 0, [1] has cos a < 0.
std::array<MiddleInner, 2> solve_eq13(const Vec3& m);
/// The paper's choice (Table 1): the four pre-rotation specific forces
/// f_b = [-sin b, 0, cos b] distinct and summing to zero, most uniform; ties
/// go to cos a < 0.
std::array<MiddleInner, 4> equal_interval_angles();
/// The 16-step equal-interval plan: at each of the 4 positions (outer at 0)
/// the outer axis turns +90 deg four times.
Plan equal_interval_plan();

/// Reads a plan file (TOML, sim/README.md "Plan files"). Throws InputError
/// naming the file, the key and the fix.
Plan read_plan_file(const std::filesystem::path& file);
/// Same, from text; `where` names the source in messages.
Plan parse_plan_text(const std::string& text, const std::string& where);
/// A plan file's text (TOML, every value the plan holds; angles and rates in
/// deg, full precision): parse_plan_text of it gives the plan back (angles
/// to the last bit of their deg conversion). `comment` lines (each prefixed
/// with "# ") go first.
std::string plan_file_text(const Plan& plan, const std::string& comment = "");

}  // namespace rig
