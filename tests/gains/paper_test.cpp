// The `paper` family on the shipped design files: Riccati accuracy, (C1)/(C2), interpolation,
// discrete realisation, DRE along the reference.
#include <gtest/gtest.h>

#include <string>

#include "design.h"
#include "paper.h"
#include "run.h"

using namespace hinf::gains;

namespace {
std::string design_path(const std::string& name) {
  return std::string(HINF_SOURCE_DIR) + "/config/designs/" + name;
}
const RunOutputs& paper_run() {
  static const RunOutputs out = [] {
    const Design d = load_design(design_path("paper.toml"));
    return run_design(d, RunOptions{});
  }();
  return out;
}
}  // namespace

TEST(PaperDesign, FileReadsAsPrinted) {
  const Design d = load_design(design_path("paper.toml"));
  EXPECT_EQ(d.family, "paper");
  EXPECT_DOUBLE_EQ(d.paper.gamma, 1e7);
  EXPECT_DOUBLE_EQ(d.paper.epsilon, 1e4);
  EXPECT_DOUBLE_EQ(d.paper.kd_radps, 25e3);
  EXPECT_DOUBLE_EQ(d.paper.kq_radps, 36e3);
  EXPECT_DOUBLE_EQ(d.motor.L_H, 359e-3);
  EXPECT_TRUE(d.motor.KT_defaulted);
  EXPECT_DOUBLE_EQ(d.motor.KT_NmPerA, 1.5 * 24.5e-3);
  ASSERT_FALSE(d.notes.empty());
  EXPECT_NE(d.notes[0].find("KT_NmPerA"), std::string::npos);
}

TEST(PaperDesign, RiccatiResidualsAndSecondMethod) {
  const RunFigures& f = paper_run().fig;
  // Issue: ARE residuals <= 1e-9 relative; second method agrees to <= 1e-8 on used entries.
  EXPECT_LT(f.max_residual_rel, 1e-9);
  EXPECT_LT(f.max_residual_rel_scaled, 1e-9);
  EXPECT_LT(f.max_second_method_diff, 1e-8);
}

TEST(PaperDesign, ConditioningOfTheKnownOrder) {
  const RunFigures& f = paper_run().fig;
  // The report gives cond(Z) 2.1e10 and Z33 2.9e9 (tools/hinf_gains/README.md, Measured): the
  // order of magnitude is what is checked (it is why the tool solves in double, never the MCU).
  EXPECT_GT(f.condZ_max, 1e9);
  EXPECT_LT(f.condZ_max, 1e11);
  EXPECT_GT(f.Z33_max, 1e9);
  EXPECT_LT(f.Z33_max, 1e10);
}

TEST(PaperDesign, ConditionsHoldAtEveryPoint) {
  const Design d = load_design(design_path("paper.toml"));
  for (double i : d.grid.values) {
    const PaperPoint p = paper_solve_point(d, i, false);
    EXPECT_LT(p.slow12, 0.0);
    EXPECT_LT(p.slow14, 0.0);
    EXPECT_LT(p.slow_comp, 0.0);
    EXPECT_GE(p.minEigP0, 0.0);
    EXPECT_GE(p.minEigZ0, 0.0);
  }
}

TEST(PaperDesign, InterpolationAtMidpointsWithinBudget) {
  // The project's budget (README.md, Performance): table interpolation error <= 1e-3 of range.
  EXPECT_LT(paper_run().fig.max_interp_err_of_range, 1e-3);
}

TEST(PaperDesign, PrintedGainsFailAt20kHzWithClearMessage) {
  const Design d = load_design(design_path("paper.toml"));
  RunOptions o;
  o.discrete_check = "require";
  o.dre = false;
  try {
    run_design(d, o);
    FAIL() << "the printed gains must fail the delayed discrete check at 20 kHz";
  } catch (const CheckError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("UNSTABLE"), std::string::npos) << m;
    EXPECT_NE(m.find("20000 Hz"), std::string::npos) << m;
    EXPECT_NE(m.find("needs f_sample >="), std::string::npos) << m;
  }
  // With "report" the failure is recorded, the table is written without the stable flag.
  const RunOutputs& out = paper_run();
  EXPECT_FALSE(out.fig.discrete_ok);
  EXPECT_FALSE(out.discrete_failure.empty());
  EXPECT_EQ(out.table.flags, 0U);
  EXPECT_GT(out.fig.rho_delay_max, 1.0);
}

TEST(PaperDesign, MinimumRatesMatchTheKnownThresholds) {
  const RunFigures& f = paper_run().fig;
  // The delayed current loop z^2 - z + kq Ts = 0 is stable for kq Ts < 1, f > kq = 36 kHz (without
  // the delay kq Ts < 2: 18 kHz); the full sampled loop's threshold is within 1 kHz of that.
  EXPECT_GT(f.min_rate_delay_Hz, 35e3);
  EXPECT_LT(f.min_rate_delay_Hz, 37e3);
  EXPECT_GT(f.min_rate_nodelay_Hz, 17e3);
  EXPECT_LT(f.min_rate_nodelay_Hz, 19e3);
}

TEST(PaperDesign, FastAndRetunedVariantsPass) {
  for (const char* f : {"paper_fast.toml", "paper_20k.toml"}) {
    const Design d = load_design(design_path(f));
    RunOptions o;
    o.dre = false;
    const RunOutputs out = run_design(d, o);  // "require" is the default: throws on failure
    EXPECT_TRUE(out.fig.discrete_ok) << f;
    EXPECT_LT(out.fig.rho_delay_max, 1.0) << f;
    EXPECT_LT(out.fig.rho_delay_mid_max, 1.0) << f;
    EXPECT_NE(out.table.flags, 0U) << f;
  }
}

TEST(PaperDesign, DreAlongReferenceConvergedAndClose) {
  const RunFigures& f = paper_run().fig;
  ASSERT_GT(f.dre_steps, 0);
  // The differential solutions stay close to the frozen table (relative to each entry's
  // magnitude): the Z entries lag by ~1 % just after reference corners, P by less.
  EXPECT_LT(f.dre_Z_used_max_rel, 5e-2);
  EXPECT_LT(f.dre_P_max_rel, 5e-2);
  // Integration accuracy: ten times tighter tolerance changes the reported figures by < 1 %.
  const Design d = load_design(design_path("paper.toml"));
  RunOptions o;
  o.dre_rtol = 1e-9;
  const RunOutputs tight = run_design(d, o);
  EXPECT_NEAR(tight.fig.dre_Z_used_max_rel, f.dre_Z_used_max_rel, 1e-2 * f.dre_Z_used_max_rel);
  EXPECT_NEAR(tight.fig.dre_P_max_rel, f.dre_P_max_rel, 1e-2 * f.dre_P_max_rel);
}
