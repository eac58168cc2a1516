// The `paper` control law (firmware/control/paper_law.h) against its double-precision golden model
// (golden_paper_law.h): random inputs, a recorded closed-loop sequence of the paper scenario, and
// behaviour (zero input, signs, angle wrap, angle source, no gains).
//
// LSB conventions of the comparison (stated, as the issue asks):
//   * the law's state formats: xi1, xi2 Q3.28 A (1 LSB = 2^-28 A), xi3 Q11.20 rad/s (2^-20 rad/s);
//   * "Q15" = the same full-scale range with 15 fractional bits of that range, i.e. the top 16 bits
//     of the int32 state: 1 LSB(Q15) = 2^16 LSB(int32) = 2^-12 A (244 uA) for xi1, xi2 and
//     2^-4 rad/s for xi3.
//     The bound is 4 LSB(Q15) per step; the tests assert it AND the much tighter bound in
//     int32 LSBs that the arithmetic actually guarantees.
//   * outputs: voltage differences converted to compare ticks with the worst case of the modulator
//     (a phase duty moves by at most 2 |dv| / v_bus: inverse Park is an isometry, min-max injection
//     at most doubles a phase change). Compared twice: the LIMITED voltage (what the modulator gets:
//     foc::limit_voltage on the firmware's request, the same d-priority circle in double on the
//     golden one, v_max = 0.57 v_bus), and the raw request where the golden request is inside the
//     firmware's +-1 pu range (with L = 359 mH, kd |id| L exceeds V_base = 63 V at 22 mA, so many
//     requests saturate: (22)/(23) with the printed inductance ask for kilovolts).
#include <gtest/gtest.h>

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "units/per_unit.h"
#include "control/feedforward.h"
#include "control/gain_interp.h"
#include "control/gain_table.h"
#include "control/paper_designs.h"
#include "control/paper_law.h"
#include "control/reference.h"
#include "foc/transforms.h"
#include "golden_paper_law.h"

namespace hinf::ctl {
// Configurations with the firmware's per-unit bases (namespace scope: template arguments).
inline constexpr PaperConfig kCfg20k = make_paper_config(kPaper20kDesign, kPaper20kLayout, hinf::pu::kIBase_A, hinf::pu::kVBase_V, 20000.0);
inline constexpr PaperConfig kCfgFast = make_paper_config(kPaperFastDesign, kPaperFastLayout, hinf::pu::kIBase_A, hinf::pu::kVBase_V, 40000.0);
static_assert(kCfg20k.ok && kCfgFast.ok, "configurations fit");
}  // namespace hinf::ctl

namespace {

using namespace hinf;
using ctl::kCfg20k;
using ctl::kCfgFast;

constexpr double kTwoPi = 6.283185307179586476925286766559;
constexpr double kQ28 = 268435456.0, kQ16 = 65536.0, kQ20 = 1048576.0;

fx::q31 pu(double a) { return static_cast<fx::q31>(std::lround(a / hinf::pu::kIBase_A * 2147483648.0)); }

// Interpolated gain buffer at i* (A), as the main loop would make it.
std::vector<std::int32_t> gains_at(const ctl::GainTable& t, double istar_A) {
  std::vector<std::int32_t> buf(t.header.entry_count);
  const auto x = static_cast<std::int32_t>(std::lround(std::ldexp(istar_A, t.header.grid_shift)));
  ctl::gain_interp(t, x, buf.data());
  return buf;
}

// The law's prepared buffer from an interpolated one (what the main loop publishes).
std::vector<std::int32_t> prepared(const ctl::PaperConfig& c, const std::vector<std::int32_t>& interp) {
  std::vector<std::int32_t> out(ctl::kPaperPreparedEntries);
  ctl::paper_prepare_gains(c, interp.data(), out.data());
  return out;
}

golden::PaperParams params(const ctl::PaperDesign& d, double f) { return golden::PaperParams{d, f, hinf::pu::kIBase_A, hinf::pu::kVBase_V}; }

double v_of(fx::q31 v_pu) { return std::ldexp(v_pu, -31) * hinf::pu::kVBase_V; }

struct Err {
  double xi12_lsb = 0, xi3_lsb = 0, v_ticks = 0, v_raw_ticks = 0, theta_rad = 0;
  double table_lsb = 0;  // state vs the golden model on the UNALIGNED table (int32 LSB)
  long n_raw = 0;  // samples with an unsaturated golden request
  void take(const Err& o) {
    xi12_lsb = std::max(xi12_lsb, o.xi12_lsb);
    xi3_lsb = std::max(xi3_lsb, o.xi3_lsb);
    v_ticks = std::max(v_ticks, o.v_ticks);
    v_raw_ticks = std::max(v_raw_ticks, o.v_raw_ticks);
    theta_rad = std::max(theta_rad, o.theta_rad);
    table_lsb = std::max(table_lsb, o.table_lsb);
    n_raw += o.n_raw;
  }
};

// Output comparison at bus voltage v_bus_V (see top): limited and raw voltages in ticks, angle.
Err compare_out(const ctl::LawOutput& fo, const golden::PaperOut& go, double v_bus_V) {
  Err e;
  const double vmax = 0.57 * v_bus_V;
  auto tk = [&](double dv) { return 2.0 * std::fabs(dv) / v_bus_V * board::pwm_arr_ticks; };
  const fx::q31 vmax_pu = static_cast<fx::q31>(std::lround(vmax / hinf::pu::kVBase_V * 2147483648.0));
  const foc::VoltageLimitOut lf = foc::limit_voltage(fo.v_pu, vmax_pu);
  const double gd = std::clamp(go.vd_V, -vmax, vmax), gl = std::sqrt(std::max(0.0, vmax * vmax - gd * gd));
  const double gq = std::clamp(go.vq_V, -gl, gl);
  e.v_ticks = std::max(tk(v_of(lf.v.d) - gd), tk(v_of(lf.v.q) - gq));
  if (std::fabs(go.vd_V) < 0.999 * hinf::pu::kVBase_V && std::fabs(go.vq_V) < 0.999 * hinf::pu::kVBase_V) {
    e.v_raw_ticks = std::max(tk(v_of(fo.v_pu.d) - go.vd_V), tk(v_of(fo.v_pu.q) - go.vq_V));
    e.n_raw = 1;
  }
  e.theta_rad = std::fabs(std::remainder(fo.theta_q32 * (kTwoPi / 4294967296.0) - go.theta_rad, kTwoPi));
  return e;
}

template <const ctl::PaperConfig& C>
Err compare(const ctl::PaperLaw<C>& f, const golden::GoldenPaperLaw& g, const ctl::LawOutput& fo, const golden::PaperOut& go) {
  Err e = compare_out(fo, go, board::v_bus_min_V);
  e.xi12_lsb = std::max(std::fabs(f.xi1_Q28_A() - g.xi(0) * kQ28), std::fabs(f.xi2_Q28_A() - g.xi(1) * kQ28));
  e.xi3_lsb = std::fabs(f.xi3_Q20_radps() - g.xi(2) * kQ20);
  return e;
}

// ---------------------------------------------------------------------------------------------
// One step from random states and inputs: the fixed-point step against the golden step from the
// SAME (dequantised) state, with the same interpolated gains.
template <const ctl::PaperConfig& C>
Err random_one_step(const ctl::GainTable& table, const ctl::PaperLayout& layout, const ctl::PaperDesign& d, double f_Hz,
                    unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  auto uni = [&](double a, double b) { return a + (b - a) * u01(rng); };
  const double g0 = std::ldexp(table.grid_mantissa[0], -table.header.grid_shift);
  const double g1 = std::ldexp(table.grid_mantissa[table.header.grid_points - 1], -table.header.grid_shift);
  Err worst;
  for (int n = 0; n < 20000; ++n) {
    const double istar = uni(g0, g1);
    const std::vector<std::int32_t> interp = gains_at(table, istar);
    const std::vector<std::int32_t> buf = prepared(C, interp);
    const golden::PaperGains gg = golden::dequantise_prepared(buf.data(), C, layout);
    const golden::PaperGains gt = golden::dequantise(interp.data(), layout);  // unaligned table
    ctl::PaperLaw<C> law;
    golden::GoldenPaperLaw gold(params(d, f_Hz)), gold_t(params(d, f_Hz));
    // every other sample in the scenario's range (|xi1|,|xi2| < 0.1 A, |xi3| < 10.4 rad/s
    // measured below), which keeps most requests unsaturated; the others wide
    const bool wide = (n % 2) != 0;
    const double sa = wide ? 1.5 : 0.1, sw = wide ? 300.0 : 12.0;
    const auto s1 = static_cast<std::int32_t>(std::lround(uni(-sa, sa) * kQ28));
    const auto s2 = static_cast<std::int32_t>(std::lround(uni(-sa, sa) * kQ28));
    const auto s3 = static_cast<std::int32_t>(std::lround(uni(-sw, sw) * kQ20));
    const auto th = static_cast<fx::angle_q32>(rng());
    law.set_state(s1, s2, s3, th);
    gold.set_state(s1 / kQ28, s2 / kQ28, s3 / kQ20, th * (kTwoPi / 4294967296.0));
    gold_t.set_state(s1 / kQ28, s2 / kQ28, s3 / kQ20, th * (kTwoPi / 4294967296.0));
    ctl::LawInput in{};
    const double ia = wide ? 1.8 : 0.004;
    in.i_meas_pu = foc::DQ{pu(uni(-ia, ia)), pu(istar + uni(-ia, ia))};
    in.ref.omega_Q16_radps = static_cast<std::int32_t>(std::lround(uni(-200.0, 200.0) * kQ16));
    in.i_ref = ctl::CurrentRef{pu(istar), static_cast<std::int32_t>(std::lround(uni(-50.0, 50.0) * kQ16))};
    in.gains = buf.data();
    (void)law.park_angle(0U);
    const ctl::LawOutput fo = law.step(in);
    law.commit(fo.v_pu, false);  // the state update (28) happens in commit
    const golden::PaperOut go = gold.step(in, &gg);
    worst.take(compare(law, gold, fo, go));
    // Against the unaligned table: the alignment's effect, bounded per row by 0.5 |x_raw| 2^-s_row
    // for every aligned entry (see paper_law.h) plus the arithmetic bound 1.5.
    (void)gold_t.step(in, &gt);
    // raw inputs of the rows: xi (Q28, Q28, Q20), y in Q1.31 pu, n in Q16
    const double xr[7] = {std::fabs(s1), std::fabs(s2), std::fabs(s3), std::fabs(static_cast<double>(in.i_meas_pu.d)),
                          std::fabs(static_cast<double>(fx::sub_sat(in.i_meas_pu.q, in.i_ref.i_ref_pu))),
                          std::fabs(s2 * (s3 / kQ20) / 4096.0), std::fabs(s1 * (s3 / kQ20) / 4096.0)};
    const std::int32_t st[3] = {law.xi1_Q28_A(), law.xi2_Q28_A(), law.xi3_Q20_radps()};
    const double sc[3] = {kQ28, kQ28, kQ20};
    for (int i = 0; i < 3; ++i) {
      double bound = 1.5;
      for (int j = 0; j < 7; ++j)
        if (C.align[7 * i + j] > 0) bound += 0.5 * (xr[j] + 1.0) * std::ldexp(1.0, -C.s_row[i]);
      const double dt = std::fabs(st[i] - gold_t.xi(i) * sc[i]);
      worst.table_lsb = std::max(worst.table_lsb, dt);
      EXPECT_LT(dt, bound) << "row " << i;
    }
  }
  return worst;
}

TEST(PaperLaw, RandomInputsOneStepMatchesGolden) {
  const Err e20 = random_one_step<kCfg20k>(tables::paper_20k::kTable, ctl::kPaper20kLayout, ctl::kPaper20kDesign, 20000.0, 1U);
  const Err ef = random_one_step<kCfgFast>(tables::paper_fast::kTable, ctl::kPaperFastLayout, ctl::kPaperFastDesign, 40000.0, 2U);
  for (const Err* e : {&e20, &ef})
    std::printf("one step, random (%s): xi1/2 %.3f LSB(Q28) xi3 %.3f LSB(Q20); v limited %.2e ticks, raw %.2e ticks (%ld "
                "unsaturated); theta %.2e rad; vs unaligned table %.2f LSB\n",
                e == &e20 ? "paper_20k" : "paper_fast", e->xi12_lsb, e->xi3_lsb, e->v_ticks, e->v_raw_ticks, e->n_raw,
                e->theta_rad, e->table_lsb);
  for (const Err& e : {e20, ef}) {
    // One rounding of the row (0.5 LSB) + truncation of <= 7 guarded terms (7 * 2^-16) + the
    // rounding of y (0.5 LSB Q28 times |Bdy| < 1) and of n (0.5 LSB Q16 times |Bdn| << 1): < 1.5.
    EXPECT_LT(e.xi12_lsb, 1.5);
    EXPECT_LT(e.xi3_lsb, 1.5);
    // the bound, 4 LSB of Q15 = 4 * 2^16 int32 LSBs
    EXPECT_LT(e.xi12_lsb, 4.0 * 65536.0);
    EXPECT_LT(e.xi3_lsb, 4.0 * 65536.0);
    // outputs within 1 compare tick (far inside: u is rounded to 2^-16 A/s, the feedforward to a
    // few LSB of Q1.31)
    EXPECT_LT(e.v_ticks, 1.0);
    EXPECT_LT(e.v_raw_ticks, 1.0);
    EXPECT_GT(e.n_raw, 1000);  // the raw comparison did run
    // theta of this period is the state itself (set exactly): only the conversion differs
    EXPECT_LT(e.theta_rad, 1e-9);
  }
}

// ---------------------------------------------------------------------------------------------
// The paper scenario in closed loop: dq-frame plant (4) with Table 1 (L = 359 mH), reference (31)
// in rpm (C^2-blended as in the firmware), load (32), measurement perturbation (33), the law's
// voltage applied one period late after the voltage limit at a 48 V bus. The fixed-point law runs
// the loop; its inputs (and gain buffers) are recorded; the golden model is then run FREE on the
// recorded inputs from xi = 0 and compared at every step (accumulated error), and also from the
// fixed law's own state at every step (one-step error).
struct Record {
  ctl::LawInput in;
  std::vector<std::int32_t> interp;  // interpolated table entries
  std::vector<std::int32_t> gains;   // the law's prepared buffer
  std::int32_t xi[3];     // fixed state after the step
  ctl::LawOutput out;
};

template <const ctl::PaperConfig& C, std::uint32_t FPwm>
std::vector<Record> run_paper_scenario(const ctl::GainTable& table, const ctl::PaperDesign& d, double t_end_s,
                                       double* max_speed_err_rpm, double* max_id_A) {
  constexpr auto ref_tab = ctl::build_paper31<FPwm>(ctl::SpeedUnit::rpm);
  static_assert(ref_tab.ok, "reference builds");
  const ctl::RefProfile prof = ref_tab.profile();
  ctl::RefCursor cur;
  const double ts = 1.0 / FPwm, R = d.R_ohm, L = d.L_H, phi = d.phi_Wb, J = d.J_kgm2, F = d.F_Nms, KT = d.KT_NmPerA;
  const int p = d.pole_pairs;
  const fx::q31 v_max = static_cast<fx::q31>(std::lround(48.0 * 0.57 / hinf::pu::kVBase_V * 2147483648.0));
  double x[3] = {0.0, 0.0, 0.0};  // id, iq, omega
  double v_prev[2] = {0.0, 0.0};
  ctl::PaperLaw<C> law;
  std::vector<Record> rec;
  const auto steps = static_cast<std::uint32_t>(t_end_s * FPwm);
  rec.reserve(steps);
  *max_speed_err_rpm = 0.0;
  *max_id_A = 0.0;
  for (std::uint32_t k = 0; k < steps; ++k) {
    const double t = k * ts;
    const ctl::RefSample ref = ctl::ref_eval(prof, k, cur);
    const ctl::CurrentRef iref = ctl::current_reference(ref, C.ff);
    const double wd = 1e-2 * std::cos(0.1 * M_PI * t) * std::exp(-2.0 * t);  // (33)
    Record r{};
    r.interp = gains_at(table, std::ldexp(iref.i_ref_pu, -31) * hinf::pu::kIBase_A);
    r.gains = prepared(C, r.interp);
    r.in.i_meas_pu = foc::DQ{pu(x[0] + wd), pu(x[1] + wd)};
    r.in.ref = ref;
    r.in.i_ref = iref;
    r.in.gains = r.gains.data();
    r.in.v_max_pu = v_max;
    (void)law.park_angle(0U);
    r.out = law.step(r.in);
    const foc::VoltageLimitOut lim = foc::limit_voltage(r.out.v_pu, v_max);
    law.commit(lim.v, lim.limited);
    r.xi[0] = law.xi1_Q28_A();
    r.xi[1] = law.xi2_Q28_A();
    r.xi[2] = law.xi3_Q20_radps();
    const double w_ref = std::ldexp(ref.omega_Q16_radps, -16);
    *max_speed_err_rpm = std::max(*max_speed_err_rpm, std::fabs(x[2] - w_ref) * 60.0 / kTwoPi);
    *max_id_A = std::max(*max_id_A, std::fabs(x[0]));
    // plant over one period with the PREVIOUS period's voltage (computation delay), RK4 x 4
    const double vd = v_prev[0], vq = v_prev[1];
    auto f = [&](const double* s, double tt, double* ds) {
      const double TL = 15e-3 * std::sin(10.0 * M_PI * tt);  // (32)
      ds[0] = p * s[1] * s[2] - R / L * s[0] + vd / L;
      ds[1] = -p * s[0] * s[2] - R / L * s[1] - phi / L * s[2] + vq / L;
      ds[2] = KT / J * s[1] - F / J * s[2] - TL / J;
    };
    const int sub = 4;
    const double h = ts / sub;
    for (int m = 0; m < sub; ++m) {
      const double tt = t + m * h;
      double k1[3], k2[3], k3[3], k4[3], s[3];
      f(x, tt, k1);
      for (int i = 0; i < 3; ++i) s[i] = x[i] + 0.5 * h * k1[i];
      f(s, tt + 0.5 * h, k2);
      for (int i = 0; i < 3; ++i) s[i] = x[i] + 0.5 * h * k2[i];
      f(s, tt + 0.5 * h, k3);
      for (int i = 0; i < 3; ++i) s[i] = x[i] + h * k3[i];
      f(s, tt + h, k4);
      for (int i = 0; i < 3; ++i) x[i] += h / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    }
    v_prev[0] = v_of(lim.v.d);
    v_prev[1] = v_of(lim.v.q);
    rec.push_back(std::move(r));
  }
  return rec;
}

template <const ctl::PaperConfig& C>
void check_recorded(const std::vector<Record>& rec, const ctl::PaperLayout& layout, const ctl::PaperDesign& d, double f_Hz,
                    const char* name) {
  golden::GoldenPaperLaw free_run(params(d, f_Hz)), free_t(params(d, f_Hz));
  Err acc, one;
  double table12 = 0, table3 = 0;  // free run on the unaligned table vs the fixed state
  for (const Record& r : rec) {
    const golden::PaperGains gg = golden::dequantise_prepared(r.gains.data(), C, layout);
    const golden::PaperGains gt = golden::dequantise(r.interp.data(), layout);
    const golden::PaperOut go = free_run.step(r.in, &gg);
    (void)free_t.step(r.in, &gt);
    table12 = std::max({table12, std::fabs(r.xi[0] - free_t.xi(0) * kQ28), std::fabs(r.xi[1] - free_t.xi(1) * kQ28)});
    table3 = std::max(table3, std::fabs(r.xi[2] - free_t.xi(2) * kQ20));
    // accumulated: golden from its own state (from xi = 0) vs the recorded fixed state/output
    Err e = compare_out(r.out, go, 48.0);  // the scenario's bus
    e.xi12_lsb = std::max(std::fabs(r.xi[0] - free_run.xi(0) * kQ28), std::fabs(r.xi[1] - free_run.xi(1) * kQ28));
    e.xi3_lsb = std::fabs(r.xi[2] - free_run.xi(2) * kQ20);
    acc.take(e);
  }
  // one step: golden from the fixed state before each step
  for (std::size_t k = 1; k < rec.size(); ++k) {
    golden::GoldenPaperLaw g(params(d, f_Hz));
    const Record& prev = rec[k - 1];
    g.set_state(prev.xi[0] / kQ28, prev.xi[1] / kQ28, prev.xi[2] / kQ20, rec[k].out.theta_q32 * (kTwoPi / 4294967296.0));
    const golden::PaperGains gg = golden::dequantise_prepared(rec[k].gains.data(), C, layout);
    const golden::PaperOut go = g.step(rec[k].in, &gg);
    Err e = compare_out(rec[k].out, go, 48.0);
    e.xi12_lsb = std::max(std::fabs(rec[k].xi[0] - g.xi(0) * kQ28), std::fabs(rec[k].xi[1] - g.xi(1) * kQ28));
    e.xi3_lsb = std::fabs(rec[k].xi[2] - g.xi(2) * kQ20);
    one.take(e);
  }
  double m1 = 0, m3 = 0;
  for (const Record& r : rec) {
    m1 = std::max({m1, std::fabs(r.xi[0] / kQ28), std::fabs(r.xi[1] / kQ28)});
    m3 = std::max(m3, std::fabs(r.xi[2] / kQ20));
  }
  std::printf("%s recorded: free-running golden on the UNALIGNED table: xi1/2 %.2f LSB(Q28) = %.2e LSB(Q15), xi3 %.2f LSB(Q20) = "
              "%.2e LSB(Q15)\n", name, table12, table12 / 65536.0, table3, table3 / 65536.0);
  EXPECT_LT(table12 / 65536.0, 4.0);  // the bound holds against the table itself too
  EXPECT_LT(table3 / 65536.0, 4.0);
  std::printf("%s recorded: max |xi1|,|xi2| %.3e A, max |xi3| %.3e rad/s; one step v limited %.2e ticks, raw %.2e ticks "
              "(%ld unsaturated)\n", name, m1, m3, one.v_ticks, one.v_raw_ticks, one.n_raw);
  std::printf("%s recorded (%zu steps): one step xi1/2 %.3f LSB(Q28) xi3 %.3f LSB(Q20); accumulated xi1/2 %.2f LSB(Q28) "
              "= %.2e LSB(Q15), xi3 %.2f LSB(Q20) = %.2e LSB(Q15); v limited %.2e ticks, raw %.2e ticks (%ld of the "
              "steps unsaturated); theta %.2e rad\n",
              name, rec.size(), one.xi12_lsb, one.xi3_lsb, acc.xi12_lsb, acc.xi12_lsb / 65536.0, acc.xi3_lsb,
              acc.xi3_lsb / 65536.0, acc.v_ticks, acc.v_raw_ticks, acc.n_raw, acc.theta_rad);
  EXPECT_LT(one.xi12_lsb, 1.5);  // as in the random test
  EXPECT_LT(one.xi3_lsb, 1.5);
  EXPECT_LT(one.v_ticks, 1.0);  // outputs within 1 compare tick (from the same state)
  EXPECT_LT(one.v_raw_ticks, 1.0);
  EXPECT_GT(one.n_raw, 1000);
  // The bound: the compensator state within 4 LSB of Q15 at every step of the scenario.
  EXPECT_LT(acc.xi12_lsb / 65536.0, 4.0);
  EXPECT_LT(acc.xi3_lsb / 65536.0, 4.0);
  // Accumulated outputs: the free-running golden state differs by the propagated rounding (above),
  // and (23) amplifies xi3 by L Ku23 = L P23 ~ 10.6 V per rad/s (1 LSB(Q20) of xi3 = 10 uV =
  // 0.002 tick at 48 V): the bound is that propagation, not the step arithmetic (checked above).
  // Measured: 0.05 (paper_20k) and 0.16 (paper_fast) tick.
  EXPECT_LT(acc.v_ticks, 1.0);
  EXPECT_LT(acc.v_raw_ticks, 1.0);
  // theta: <= 0.5 angle LSB rounding per step plus the xi3 difference integrated; 1e-4 rad is
  // < 0.02 % of the Park rotation's effect on any current (sin(1e-4) = 1e-4)
  EXPECT_LT(acc.theta_rad, 1e-4);
}

TEST(PaperLaw, RecordedPaperScenario20kMatchesGolden) {
  double werr = 0, idmax = 0;
  const auto rec = run_paper_scenario<kCfg20k, 20000U>(tables::paper_20k::kTable, ctl::kPaper20kDesign, 10.0, &werr, &idmax);
  std::printf("paper_20k dq closed loop 10 s: max |w - w*| %.1f rpm, max |id| %.2e A\n", werr, idmax);
  // The loop is stable (the tool's discrete check): bounded id, not a runaway.
  EXPECT_LT(idmax, 0.1);
  check_recorded<kCfg20k>(rec, ctl::kPaper20kLayout, ctl::kPaper20kDesign, 20000.0, "paper_20k");
}

TEST(PaperLaw, RecordedPaperScenarioFastMatchesGolden) {
  double werr = 0, idmax = 0;
  const auto rec = run_paper_scenario<kCfgFast, 40000U>(tables::paper_fast::kTable, ctl::kPaperFastDesign, 5.0, &werr, &idmax);
  std::printf("paper_fast dq closed loop 5 s: max |w - w*| %.1f rpm, max |id| %.2e A\n", werr, idmax);
  EXPECT_LT(idmax, 0.1);
  check_recorded<kCfgFast>(rec, ctl::kPaperFastLayout, ctl::kPaperFastDesign, 40000.0, "paper_fast");
}

// ---------------------------------------------------------------------------------------------
// Behaviour.

TEST(PaperLaw, ZeroInputKeepsZeroState) {
  const std::vector<std::int32_t> buf = prepared(kCfg20k, gains_at(tables::paper_20k::kTable, 0.0));
  ctl::PaperLaw<kCfg20k> law;
  ctl::LawInput in{};
  in.gains = buf.data();
  for (int k = 0; k < 1000; ++k) {
    EXPECT_EQ(law.park_angle(0x12345678U), 0U);
    const ctl::LawOutput o = law.step(in);
    ASSERT_EQ(o.v_pu.d, 0);
    ASSERT_EQ(o.v_pu.q, 0);
    ASSERT_EQ(o.theta_q32, 0U);
    ASSERT_EQ(o.omega_e_Q16_radps, 0);
  }
  EXPECT_EQ(law.xi1_Q28_A(), 0);
  EXPECT_EQ(law.xi2_Q28_A(), 0);
  EXPECT_EQ(law.xi3_Q20_radps(), 0);
  EXPECT_EQ(law.theta_hat_q32(), 0U);
}

TEST(PaperLaw, SignConventions) {
  // Current loops alone (no gains): +id -> v_d < 0 (-L kd id), +(iq - i*) -> v_q < 0, values as
  // (22)/(23) with w* = 0, i* = 0: v = -L k i.
  ctl::PaperLaw<kCfg20k> law;
  ctl::LawInput in{};
  in.i_meas_pu = foc::DQ{pu(0.001), pu(0.002)};  // 1 mA, 2 mA: 2.9 V, 5.7 V (L = 359 mH)
  (void)law.park_angle(0U);
  const ctl::LawOutput o = law.step(in);
  // tolerance: pu() rounds the current to 2^-31 I_base (~2e-9 A, x L kd = 6e-6 V) plus Q16 A/s rounding
  EXPECT_NEAR(v_of(o.v_pu.d), -0.359 * 8e3 * 0.001, 1e-4);
  EXPECT_NEAR(v_of(o.v_pu.q), -0.359 * 8e3 * 0.002, 1e-4);
  EXPECT_EQ(law.xi1_Q28_A(), 0);  // no gains: state held

  // Compensator: a constant measured id > 0 drives xi1 > 0 (the estimator follows y), and a
  // positive xi1 gives u_d < 0 (u = -B2' P xi, P11 > 0), i.e. v_d below the bare current loop.
  const std::vector<std::int32_t> interp0 = gains_at(tables::paper_20k::kTable, 0.0);
  const std::vector<std::int32_t> buf = prepared(kCfg20k, interp0);
  ctl::PaperLaw<kCfg20k> c;
  ctl::LawInput y{};
  y.i_meas_pu = foc::DQ{pu(0.001), 0};
  y.gains = buf.data();
  for (int k = 0; k < 200; ++k) {
    (void)c.park_angle(0U);
    c.commit(c.step(y).v_pu, false);
  }
  EXPECT_GT(c.xi1_Q28_A(), 0);
  ctl::PaperLaw<kCfg20k> bare;
  ctl::LawInput yb = y;
  yb.gains = nullptr;
  c.set_state(static_cast<std::int32_t>(0.01 * kQ28), 0, 0, 0U);  // xi1 = 10 mA: u_d = -P11 xi1
  (void)c.park_angle(0U);
  (void)bare.park_angle(0U);
  const double dv = v_of(c.step(y).v_pu.d) - v_of(bare.step(yb).v_pu.d);
  const double p11 = std::ldexp(interp0[tables::paper_20k::kEntry_P11], -tables::paper_20k::kEntryShift[tables::paper_20k::kEntry_P11]);
  EXPECT_GT(p11, 0.0);
  EXPECT_LT(dv, 0.0);
  EXPECT_NEAR(dv, -0.359 * p11 * 0.01, 1e-6);  // L u_d; tolerance: Q16 A/s rounding (2.7e-6 V / 2)

  // Angle (30): xi3 > 0 advances theta faster than w* alone, by Ts p xi3 per period.
  ctl::PaperLaw<kCfg20k> a;
  a.set_state(0, 0, static_cast<std::int32_t>(10.0 * kQ20), 0U);  // xi3 = 10 rad/s
  ctl::LawInput w{};
  w.ref.omega_Q16_radps = static_cast<std::int32_t>(100.0 * kQ16);
  (void)a.park_angle(0U);
  const ctl::LawOutput ao = a.step(w);
  a.commit(ao.v_pu, false);  // theta advances in commit
  const double dtheta = a.theta_hat_q32() * (kTwoPi / 4294967296.0);
  EXPECT_NEAR(dtheta, 110.0 / 20000.0, 1e-9);  // Ts (xi3 + w*), p = 1
  EXPECT_EQ(ao.omega_e_Q16_radps, static_cast<std::int32_t>(110.0 * kQ16));
}

TEST(PaperLaw, AngleAccumulatorWraps) {
  ctl::PaperLaw<kCfg20k> law;
  ctl::LawInput in{};
  in.ref.omega_Q16_radps = static_cast<std::int32_t>(150.0 * kQ16);  // 150 rad/s forward
  law.set_state(0, 0, 0, 0xFFFFFF00U);
  (void)law.park_angle(0U);
  law.commit(law.step(in).v_pu, false);
  // 150 rad/s * 50 us = 7.5e-3 rad = 5.13e6 LSB: past 2^32 -> small positive
  const fx::angle_q32 th = law.theta_hat_q32();
  EXPECT_LT(th, 0x01000000U);
  EXPECT_NEAR(static_cast<double>(th) + 256.0, 7.5e-3 / kTwoPi * 4294967296.0, 1.0);
  // backwards across zero
  in.ref.omega_Q16_radps = -in.ref.omega_Q16_radps;
  law.set_state(0, 0, 0, 0x00000100U);
  (void)law.park_angle(0U);
  law.commit(law.step(in).v_pu, false);
  EXPECT_GT(law.theta_hat_q32(), 0xFF000000U);
  // many turns: 20000 periods at 150 rad/s = 150 rad = 23.87 turns, error <= 0.5 LSB per period
  law.set_state(0, 0, 0, 0U);
  in.ref.omega_Q16_radps = static_cast<std::int32_t>(150.0 * kQ16);
  for (int k = 0; k < 20000; ++k) {
    (void)law.park_angle(0U);
    law.commit(law.step(in).v_pu, false);
  }
  const double turns = 150.0 / kTwoPi;
  const double frac = turns - std::floor(turns);
  EXPECT_NEAR(law.theta_hat_q32(), frac * 4294967296.0, 20000 * 0.5 + 1.0);
}

TEST(PaperLaw, SensorAngleSource) {
  ctl::PaperLaw<kCfg20k> law;
  law.set_angle_source(ctl::PaperAngleSource::sensor);
  ctl::LawInput in{};
  in.ref.omega_Q16_radps = static_cast<std::int32_t>(100.0 * kQ16);
  in.omega_meas_Q16_radps = static_cast<std::int32_t>(90.0 * kQ16);
  EXPECT_EQ(law.park_angle(0xABCD0000U), 0xABCD0000U);
  const ctl::LawOutput o = law.step(in);
  EXPECT_EQ(o.theta_q32, 0xABCD0000U);
  EXPECT_EQ(o.omega_e_Q16_radps, in.omega_meas_Q16_radps);
  law.commit(o.v_pu, false);
  EXPECT_NE(law.theta_hat_q32(), 0U);  // the estimate (30) keeps integrating for observation
  law.reset();
  EXPECT_EQ(law.theta_hat_q32(), 0U);
  EXPECT_EQ(law.park_angle(7U), 7U);  // reset keeps the source
}

TEST(PaperLaw, ShippedTablesVerifyWithTheStableFlag) {
  EXPECT_EQ(ctl::verify_gain_table(tables::paper_20k::kTable, ctl::kGainTableFlagDiscreteLoopStable), ctl::GainTableStatus::kOk);
  EXPECT_EQ(ctl::verify_gain_table(tables::paper_fast::kTable, ctl::kGainTableFlagDiscreteLoopStable), ctl::GainTableStatus::kOk);
  EXPECT_EQ(tables::paper_20k::kSamplePeriod_ns, 50000U);
  EXPECT_EQ(tables::paper_fast::kSamplePeriod_ns, 25000U);
  // a configuration whose rate does not match the table's is refused (compile-time ok flag)
  constexpr ctl::PaperConfig bad = ctl::make_paper_config(ctl::kPaperFastDesign, ctl::kPaperFastLayout, hinf::pu::kIBase_A, hinf::pu::kVBase_V, 20000.0);
  EXPECT_FALSE(bad.ok);
}

// The main loop's scheduling of the paper table (paper_schedule): the interpolated, prepared
// buffer; without the compensator (Fig. 3, paper_without_hinf) the same with the Ku rows zeroed.
TEST(PaperLaw, ScheduleInterpolatesPreparesAndZeroesKuWithoutTheCompensator) {
  const ctl::GainTable& t = tables::paper_20k::kTable;
  for (const double istar_A : {0.0, 0.0123, 0.31, -0.2}) {
    const auto x = static_cast<std::int32_t>(std::lround(std::ldexp(istar_A, t.header.grid_shift)));
    const std::vector<std::int32_t> want = prepared(kCfg20k, gains_at(t, istar_A));
    std::vector<std::int32_t> with(ctl::kPaperPreparedEntries, -1), without(ctl::kPaperPreparedEntries, -1);
    ctl::paper_schedule(kCfg20k, t, x, true, with.data());
    ctl::paper_schedule(kCfg20k, t, x, false, without.data());
    EXPECT_EQ(with, want) << "i* = " << istar_A;
    int ku_nonzero = 0;
    for (unsigned e = 0; e < ctl::kPaperPreparedEntries; ++e) {
      const bool ku = e >= ctl::kPaperPreparedEntries - 6U;  // rows u_d, u_q: the last 6 entries
      EXPECT_EQ(without[e], ku ? 0 : want[e]) << "entry " << e << ", i* = " << istar_A;
      if (ku && want[e] != 0) ++ku_nonzero;
    }
    EXPECT_GT(ku_nonzero, 0) << "the compensator's rows carry gains (so zeroing them is seen)";
  }
}

// The PaperDesign constants compiled into the firmware equal the design files and their motor.
TEST(PaperDesigns, MatchDesignFiles) {
  struct Case {
    const char* file;
    ctl::PaperDesign d;
  };
  for (const Case& c : {Case{"config/designs/paper_20k.toml", ctl::kPaper20kDesign}, Case{"config/designs/paper_fast.toml", ctl::kPaperFastDesign}}) {
    const std::string path = std::string(HINF_SOURCE_DIR) + "/" + c.file;
    const toml::table t = toml::parse_file(path);
    EXPECT_EQ(t["controller"]["kd_radps"].value<double>().value(), c.d.kd_radps) << path;
    EXPECT_EQ(t["controller"]["kq_radps"].value<double>().value(), c.d.kq_radps) << path;
    const std::string motor = std::string(HINF_SOURCE_DIR) + "/config/designs/" + t["design"]["motor"].value<std::string>().value();
    const toml::table m = toml::parse_file(motor);
    EXPECT_EQ(m["motor"]["R_ohm"].value<double>().value(), c.d.R_ohm) << motor;
    EXPECT_EQ(m["motor"]["L_H"].value<double>().value(), c.d.L_H) << motor;
    EXPECT_EQ(m["motor"]["phi_Wb"].value<double>().value(), c.d.phi_Wb) << motor;
    EXPECT_EQ(m["motor"]["F_Nms"].value<double>().value(), c.d.F_Nms) << motor;
    EXPECT_EQ(m["motor"]["J_kgm2"].value<double>().value(), c.d.J_kgm2) << motor;
    EXPECT_EQ(m["motor"]["pole_pairs"].value<int>().value(), c.d.pole_pairs) << motor;
    EXPECT_FALSE(m["motor"]["KT_NmPerA"]) << motor << ": KT given; kPaperKT_NmPerA assumes the 1.5 p phi default";
    EXPECT_DOUBLE_EQ(c.d.KT_NmPerA, 1.5 * c.d.pole_pairs * c.d.phi_Wb);
  }
}

}  // namespace
