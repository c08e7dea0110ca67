// rigcal plan [--plan equal-interval|FILE] [--sigma-y2 1e-4]: the plan, the
// rank and condition of its observation matrix, the predicted sigmas. Phi
// comes from the plan's nominal trajectory (rig/calib/plan_observation.h),
// not from an emulated run: this command needs no emulator.
#include <cmath>
#include <cstdio>
#include <memory>

#include "commands.h"
#include "rig/calib/least_squares.h"
#include "rig/calib/plan_observation.h"
#include "rig/calib/systematic_solver.h"
#include "rig/proto/plan.h"

namespace rig::rigcal {
namespace {

struct PlanArgs {
  std::string plan = "equal-interval";
  double sigma_y2 = 1e-4;
  double align_s = 300, dwell_s = 300, rate_dps = 1.0, latitude_deg = 45.0;
};

/// The paper's Eq. (42) predicted sigmas for sigma(Y2') = 1e-4 m/s^2.
double paper_eq42(int i) {
  switch (i) {
    case rig::dKax:
      return 1.6868;
    case rig::dKay:
      return 1.9752;
    case rig::dKaz:
      return 1.5603;
    case rig::Bax:
      return 9.9298;
    case rig::Bay:
      return 9.9297;
    case rig::Baz:
      return 9.9298;
    case rig::dKgx:
      return 1.7244;
    case rig::dKgy:
      return 1.7581;
    case rig::dKgz:
      return 1.3460;
    case rig::Bgx:
      return 0.0037;
    case rig::Bgy:
      return 0.0035;
    case rig::Bgz:
      return 0.0036;
    default:
      return NAN;
  }
}

int cmd_plan(const PlanArgs& a) {
  const rig::Plan plan =
      a.plan == "equal-interval" ? rig::equal_interval_plan() : rig::read_plan_file(a.plan);
  rig::PlanTiming timing;
  timing.align_s = a.align_s;
  timing.dwell_s = a.dwell_s;
  timing.rate_radps = a.rate_dps * rig::kDeg;
  // The paper's rig (horizontal table, the emulator's default axes); 50 Hz
  // is plenty for Phi.
  rig::NominalRig nominal;
  nominal.info.site.latitude_rad = a.latitude_deg * rig::kDeg;
  nominal.info.imu_rate_hz = 50;
  // The plan's own windows and rates win over --align-s, --dwell-s, --rate-dps.
  const rig::TimedPlan timed = rig::timed_plan(plan, timing);
  std::printf("plan %s: %d positions, %d steps (align %.0f s, dwell %.0f s, %.3g deg/s)\n",
              plan.name.c_str(), static_cast<int>(plan.positions.size()), plan.step_count(),
              timed.timing.align_s, timed.timing.dwell_s, timed.timing.rate_radps / rig::kDeg);
  static const char* axis_name[] = {"outer", "middle", "inner"};
  int step = 0;
  for (size_t p = 0; p < timed.positions.size(); ++p) {
    const auto& pos = timed.positions[p];
    std::printf("  position %zu:", p + 1);
    for (int ax = 0; ax < 3; ++ax)
      if (pos.angle_rad[ax])
        std::printf(" %s %.4f deg", axis_name[ax], *pos.angle_rad[ax] / rig::kDeg);
    if (pos.static_s > 0) std::printf(" (static window %.0f s)", pos.static_s);
    if (!pos.rotations.empty()) std::printf(" (align %.0f s)", pos.align_s);
    std::printf("\n");
    for (const auto& r : pos.rotations)
      std::printf("    step %2d: turn %s by %+.1f deg at %.3g deg/s, dwell %.0f s\n", ++step,
                  axis_name[r.axis], r.angle_rad / rig::kDeg, r.rate_radps / rig::kDeg, r.dwell_s);
  }
  const Eigen::MatrixXd Phi = rig::plan_observation_matrix(plan, timing, nominal);
  const rig::LeastSquaresResult ls =
      rig::solve_least_squares(Phi, Eigen::VectorXd::Zero(Phi.rows()));
  std::printf("\nobservation matrix Phi: %d x 21, rank %d, condition %.4g (columns normalised)\n",
              static_cast<int>(Phi.rows()), ls.rank, ls.condition);
  if (ls.rank < rig::kNumParams) {
    std::printf("unobservable: %s\n", rig::join_names(ls.unobservable, rig::param_names()).c_str());
    return rig::kExitUsage;
  }
  std::printf("\npredicted 1-sigma for sigma(Y2) = %.3g m/s^2 on every observation:\n", a.sigma_y2);
  std::printf("%-6s %-7s %12s %12s\n", "param", "unit", "rigcal", "paper Eq.42");
  for (int i = 0; i < rig::kNumParams; ++i) {
    const double sig = a.sigma_y2 * std::sqrt(ls.cov_unit(i, i)) / rig::param_unit_si(i);
    const double p = paper_eq42(i) * a.sigma_y2 / 1e-4;
    const std::string name(rig::kParamNames[i]), unit(rig::param_unit_name(i));
    if (std::isnan(p) || a.plan != "equal-interval")
      std::printf("%-6s %-7s %12.4f %12s\n", name.c_str(), unit.c_str(), sig, "-");
    else
      std::printf("%-6s %-7s %12.4f %12.4f\n", name.c_str(), unit.c_str(), sig, p);
  }
  if (a.plan == "equal-interval")
    std::printf(
        "\nWhere they differ: the paper's Eq. (42) does not follow from its own model under\n"
        "any consistent reading we found. Its bias sigmas equal sigma(Y2) itself (9.93 ug for\n"
        "1e-4 m/s^2), as if each bias were seen once with unit gain, while 16 steps x 3 axes\n"
        "observe each bias many times (ours: ~4x smaller); its scale-factor and gyro-bias\n"
        "sigmas are 2.5-4x smaller than these 48 observations allow, with no single factor\n"
        "(units, g, rotation time) mapping one set onto the other. Its expanded Phi\n"
        "(Eq. 24/34/36/37) carries typos; ours is derived from the linearised error model\n"
        "along the navigated trajectory (calib/README.md) and checked against finite\n"
        "differences of the navigator. For a real run, `rigcal solve` scales these by the\n"
        "measured Y2 scatter (about 1.8e-5 m/s^2 for the paper's noise and 300 s dwells).\n");
  return rig::kExitOk;
}

}  // namespace

Command add_plan_command(CLI::App& app) {
  auto a = std::make_shared<PlanArgs>();
  auto* plan = app.add_subcommand("plan", "print a plan, its observability and predicted sigmas");
  plan->add_option("--plan", a->plan, "equal-interval or a plan file (TOML, see sim/README.md)");
  plan->add_option("--sigma-y2", a->sigma_y2, "1-sigma of each Y2 observation (m/s^2)")
      ->check(CLI::PositiveNumber);
  plan->add_option("--align-s", a->align_s, "alignment window (s)")->check(CLI::PositiveNumber);
  plan->add_option("--dwell-s", a->dwell_s, "dwell (s)")->check(CLI::PositiveNumber);
  plan->add_option("--rate-dps", a->rate_dps, "rotation rate (deg/s)")->check(CLI::PositiveNumber);
  plan->add_option("--latitude-deg", a->latitude_deg, "site latitude (deg)")
      ->check(CLI::Range(-89.0, 89.0));
  return [plan, a]() -> int { return *plan ? cmd_plan(*a) : -1; };
}

}  // namespace rig::rigcal
