// rigcal design (calib/README.md "Designing a plan"): a deterministic search
// for a calibration plan that fits a time budget on a given table and
// minimises the predicted (plan_covariance.h) sigma of a term set, each
// normalised by its target.
//
// The search space: one position (start angles in 45-deg steps) followed by
// a chain of K turns of +-90 or +-180 deg about the axes that may move (a
// step's alignment is the previous step's dwell, so every static second
// serves twice), one cruise rate (the table's limit / sqrt(2)^level, down
// to 1/32 of it), per-step dwells and the first alignment filling the budget; plus the
// paper's four-position geometry and the PSINS-style 19-position chain with
// their windows scaled to the budget. Per K: seeded random and structured
// starts, then hill climbing on single changes (a turn's axis, sense or
// size, a start angle, two turns swapped, the rate, a dwell's share), and
// the two best lengths climb twice as long again (polish). K runs
// in parallel, each with its own generator (seed, K): the result depends on
// the seed only.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "rig/base/term_set.h"
#include "rig/calib/plan_covariance.h"
#include "rig/proto/plan.h"

namespace rig {

/// What the design may do with the table.
struct DesignTable {
  NominalRig rig;  ///< site, geometry, per-axis rate and acceleration limits
  std::array<bool, base::kNumAxes> moves{true, true, true};
  /// Cumulative-angle limit per axis (|angle| <= it, rad); absent: slip rings.
  std::array<std::optional<double>, base::kNumAxes> cable_wrap_rad{};
  double settle_s = 1.0;  ///< at rest before in position (s)
};

enum class DesignObjective { worst, d_optimal };
std::string design_objective_name(DesignObjective o);
DesignObjective parse_design_objective(const std::string& text);

struct DesignOptions {
  double budget_s = 1800;
  PlanMethod method = PlanMethod::systematic;
  TermSet terms;
  DesignObjective objective = DesignObjective::worst;
  TermVec targets = TermVec::Zero();  ///< SI, > 0 for every term of `terms`
  NoiseDensities q;
  uint64_t seed = 1;
  int threads = 0;       ///< 0: one per core (at most 2)
  int iterations = 160;  ///< hill-climbing changes per chain length
  /// Progress lines (one per finished chain length and stage).
  std::function<void(const std::string&)> progress;
};

struct DesignResult {
  Plan plan;
  PlanCovariance covariance;
  double objective = 0;  ///< worst: max sigma/target; d-optimal: log det of the normalised cov
  double worst_normalised = 0;      ///< max sigma / target
  double geometric_normalised = 0;  ///< exp(log det / (2 m)): geometric mean of sigma/target
  std::string structure;            ///< "chain of 20 turns", "paper geometry", "psins-style"
  int evaluations = 0;
  double seconds = 0;  ///< wall time of the search
};

/// max sigma/target and log det of the target-normalised covariance.
double design_worst_normalised(const PlanCovariance& c, const TermVec& targets);
double design_log_det(const PlanCovariance& c, const TermVec& targets);

/// Throws InputError (one line, what and by how much) when the budget is too
/// short for any observable plan, or no plan fits the table.
DesignResult design_plan(const DesignTable& table, const DesignOptions& opt);

/// The PSINS-style 19-position plan (calib/README.md "Designing a plan"):
/// from (0, 0, 0), 18 turns of 90 deg cycling inner, middle, outer, +90 for
/// the first nine and -90 for the last nine, 10 deg/s at 10 deg/s^2, 20-s
/// alignment and dwells.
Plan psins_style_plan();

/// Whether `plan` keeps every axis within the table's cable wraps and turns
/// only the axes that may move.
bool plan_fits_table(const Plan& plan, const DesignTable& table);

}  // namespace rig
