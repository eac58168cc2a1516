// The `robust` family on config/designs/robust.toml: DARE accuracy, discrete closed loop at
// grid points and midpoints, table shape, sensitivity and load-rejection figures.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "design.h"
#include "robust.h"
#include "run.h"

using namespace hinf::gains;

namespace {
const RunOutputs& robust_run() {
  static const RunOutputs out = [] {
    return run_design(load_design(std::string(HINF_SOURCE_DIR) + "/config/designs/robust.toml"), RunOptions{});
  }();
  return out;
}
}  // namespace

TEST(RobustDesign, GridAndTableShape) {
  const RunOutputs& o = robust_run();
  // robust.toml: a 10 rad/s base grid over +-180 rad/s (37 points), refined by the tool.
  EXPECT_EQ(o.fig.base_points, 37U);
  EXPECT_EQ(o.fig.grid_points, o.table.grid.size());
  EXPECT_GT(o.table.grid.size(), 37U);
  EXPECT_LE(o.table.grid.size(), 320U);  // robust.toml [grid] max_points
  EXPECT_EQ(o.table.names.size(), 75U);
  EXPECT_EQ(o.table.names.front(), "Az11");
  EXPECT_EQ(o.table.names.back(), "I0");
  const std::string head = o.csv.substr(0, o.csv.find('\n'));
  EXPECT_EQ(head.rfind("omega_star_radps,Az11,Az12,", 0), 0U) << head;
  EXPECT_NE(head.find(",Lk52,K11,"), std::string::npos) << head;
  // One row per grid point.
  EXPECT_EQ(static_cast<size_t>(std::count(o.csv.begin(), o.csv.end(), '\n')), o.table.grid.size() + 1);
  // The refined grid is strictly increasing, keeps every base point, and is symmetric (the
  // design is symmetric in omega*, so is the refinement).
  const auto& g = o.table.grid;
  for (size_t k = 0; k + 1 < g.size(); ++k) EXPECT_LT(g[k], g[k + 1]) << k;
  for (int k = 0; k <= 36; ++k) EXPECT_TRUE(std::binary_search(g.begin(), g.end(), -180.0 + 10.0 * k)) << k;
  for (size_t k = 0; k < g.size(); ++k) EXPECT_EQ(g[k], -g[g.size() - 1 - k]) << k;
}

TEST(RobustDesign, RefinementMeetsTheBudgetAtEveryMidpoint) {
  const RunOutputs& o = robust_run();
  // run_robust solves every midpoint of the final grid again, independently of the refinement's
  // own bookkeeping: the budget (<= 1e-3 of each entry's range, README.md) holds at each one,
  // for every entry class.
  EXPECT_LE(o.fig.max_interp_err_of_range, 1e-3);
  EXPECT_LE(o.fig.interp_err_outside_emf_onset, 1e-3);
  ASSERT_EQ(o.fig.interp_by_class.size(), 5U);
  for (const auto& [cls, v] : o.fig.interp_by_class) {
    EXPECT_LE(v, 1e-3) << cls;
    EXPECT_GT(v, 0.0) << cls;
  }
  // The report lists every midpoint with its worst error; parse it back: all within budget.
  const std::string& r = o.report;
  size_t p = r.find("| midpoint omega* | worst entry | error / range |");
  ASSERT_NE(p, std::string::npos);
  size_t rows = 0;
  p = r.find('\n', r.find('\n', p) + 1) + 1;  // skip header and separator
  while (p < r.size() && r[p] == '|') {
    const size_t e = r.find('\n', p);
    const std::string line = r.substr(p, e - p);
    size_t c1 = line.find('|', 1), c2 = line.find('|', c1 + 1), c3 = line.find('|', c2 + 1);
    const double err = std::stod(line.substr(c2 + 1, c3 - c2 - 1));
    EXPECT_LE(err, 1e-3) << line;
    ++rows;
    p = e + 1;
  }
  EXPECT_EQ(rows, o.table.grid.size() - 1);
}

TEST(RobustDesign, RefinedIntervalsAlsoHoldAtQuarterPoints) {
  // The budget is checked at midpoints. Guard against structure the midpoint does not see:
  // exact solves at 1/4 and 3/4 of every interval of the refined grid. For an entry that is
  // locally quadratic the error there is 3/4 of the midpoint error, so the budget itself is the
  // bound (measured 7.6e-4 of range, Az13 in the holding-current taper; README "Grid refinement").
  const RunOutputs& o = robust_run();
  const Design d = load_design(std::string(HINF_SOURCE_DIR) + "/config/designs/robust.toml");
  const auto& g = o.table.grid;
  const auto& rows = o.table.rows;
  const size_t ne = o.table.names.size();
  std::vector<double> lo(ne, 1e300), hi(ne, -1e300), amax(ne, 0.0);
  for (const auto& row : rows)
    for (size_t e = 0; e < ne; ++e) { lo[e] = std::min(lo[e], row[e]); hi[e] = std::max(hi[e], row[e]); amax[e] = std::max(amax[e], std::abs(row[e])); }
  double worst = 0;
  std::string where;
  for (size_t k = 0; k + 1 < g.size(); ++k) {
    for (double f : {0.25, 0.75}) {
      const double x = g[k] + f * (g[k + 1] - g[k]);
      const std::vector<double> ex = robust_table_row(d, x, "quarter point");
      for (size_t e = 0; e < ne; ++e) {
        if (amax[e] == 0) continue;
        const double range = std::max(hi[e] - lo[e], 1e-6 * amax[e]);
        const double err = std::abs(rows[k][e] + f * (rows[k + 1][e] - rows[k][e]) - ex[e]) / range;
        if (err > worst) { worst = err; where = o.table.names[e] + " at " + std::to_string(x); }
      }
    }
  }
  std::printf("quarter points: worst %.3e of range (%s)\n", worst, where.c_str());
  EXPECT_LE(worst, 1e-3) << where;
}

TEST(RobustDesign, DareResidualsAndSecondMethod) {
  const RunFigures& f = robust_run().fig;
  EXPECT_LT(f.max_residual_rel, 1e-9);
  EXPECT_LT(f.max_second_method_diff, 1e-8);
}

TEST(RobustDesign, DiscreteLoopStableAtPointsAndMidpoints) {
  const RunOutputs& o = robust_run();
  EXPECT_TRUE(o.fig.discrete_ok);
  EXPECT_LT(o.fig.rho_delay_max, 1.0);
  EXPECT_LT(o.fig.rho_delay_mid_max, 1.0);
  EXPECT_NE(o.table.flags, 0U);
}

TEST(RobustDesign, HoldingCurrentTaper) {
  // robust.toml: 1 A up to 20 rad/s, raised cosine down to the running floor run_current_A
  // (0.2 A) at 45 rad/s and above.
  const RunOutputs& o = robust_run();
  const double floor_A = load_design(std::string(HINF_SOURCE_DIR) + "/config/designs/robust.toml").robust.run_current_A;
  EXPECT_DOUBLE_EQ(floor_A, 0.2);
  const size_t i0 = o.table.names.size() - 1;
  for (size_t k = 0; k < o.table.grid.size(); ++k) {
    const double w = std::abs(o.table.grid[k]), I0 = o.table.rows[k][i0];
    if (w <= 20.0) {
      EXPECT_DOUBLE_EQ(I0, 1.0) << w;
    } else if (w >= 45.0) {
      EXPECT_DOUBLE_EQ(I0, floor_A) << w;
    } else {
      EXPECT_TRUE(I0 > floor_A && I0 < 1.0) << w;
    }
  }
}

TEST(RobustDesign, LoadRejectionFigure) {
  const RunFigures& f = robust_run().fig;
  // Open loop the load moves the rotor by 1/|F + j 10 pi J| = 6.2e3 rad/s per N m at 5 Hz;
  // the closed loop must reject it by more than a factor 10 at every grid point.
  const double open_loop = 1.0 / std::hypot(0.157e-3, 10 * M_PI * 1.1e-6);
  EXPECT_GT(f.load_5Hz_max_radps_per_Nm, 0.0);
  EXPECT_LT(f.load_5Hz_max_radps_per_Nm, open_loop / 10);
}

TEST(RobustDesign, SensitivityAndInterpolationReported) {
  const RunOutputs& o = robust_run();
  EXPECT_GT(o.fig.sens_rho_max, 0.0);
  EXPECT_NE(o.report.find("rho R-10%"), std::string::npos);
  EXPECT_NE(o.report.find("Per midpoint"), std::string::npos);
  EXPECT_NE(o.report.find("was refined by bisecting"), std::string::npos);
  EXPECT_NE(o.report.find("| from | to | step | intervals |"), std::string::npos);
}

TEST(RobustDesign, ToleratedRangeAndLoadResponseOnTheRealMotor) {
  const RunFigures& f = robust_run().fig;
  // robust.toml (design resistance = the motor's R, r_nu = 1e-9) is marginal at its own design
  // point: the sampled loop turns unstable just below it in R and within a few percent in L
  // (issue 16: the cause of the faults at R x 0.8 and L x 0.8 .. 1.2). The bisection brackets
  // the edge within 2^-12 of its search interval.
  EXPECT_NEAR(f.box.tol_R_lo, 4.3, 0.01);
  EXPECT_GT(f.box.tol_R_hi, 1.3 * 4.3);
  EXPECT_GT(f.box.tol_L_lo, 0.9 * 3.59e-3);
  EXPECT_LT(f.box.tol_L_lo, 3.59e-3);
  EXPECT_LT(f.box.tol_L_hi, 1.1 * 3.59e-3);
  EXPECT_FALSE(f.box.present);
  // The load response is measured on the real motor (full back-EMF at every speed): (32) gives
  // about 13.7 rpm near 10 rad/s, where the design model's tapered EMF term gave 5 rpm.
  const double rpm = 15e-3 * f.load_5Hz_max_radps_per_Nm * 60 / (2 * M_PI);
  EXPECT_GT(rpm, 10.0);
  EXPECT_LT(rpm, 20.0);
}

TEST(RobustDesign, AdaptDesignReportsItsDeclaredBox) {
  // robust_adapt.toml: design resistance 0.3 R, r_nu = 1e-8, [robustness] with the estimators'
  // error bands (check = "report"). Its tolerated range starts at its own design resistance and
  // is wider in L than robust.toml's (x 1.05; measured x 1.10); the report carries the box verdict
  // and the stuck-estimate line.
  const RunOutputs o = run_design(load_design(std::string(HINF_SOURCE_DIR) + "/config/designs/robust_adapt.toml"), RunOptions{});
  EXPECT_TRUE(o.fig.box.present);
  EXPECT_NEAR(o.fig.box.tol_R_lo, 1.29, 0.01);
  EXPECT_GT(o.fig.box.tol_L_hi, 1.08 * 3.59e-3);
  EXPECT_NEAR(o.fig.box.Re_lo, 1.29 - 0.035 * 4.3, 1e-9);
  EXPECT_NEAR(o.fig.box.L_lo, 3.59e-3 / 1.03, 1e-12);
  EXPECT_GT(o.fig.box.stuck_rho_max, 1.0);  // a stuck estimate over the plant box is not tolerated
  EXPECT_NE(o.report.find("## Robustness"), std::string::npos);
  EXPECT_NE(o.report.find("A stuck estimate"), std::string::npos);
  EXPECT_EQ(o.fig.box.ok, o.fig.box.rho_max < 1.0);
  EXPECT_EQ(o.warnings.empty(), o.fig.box.ok);
}
