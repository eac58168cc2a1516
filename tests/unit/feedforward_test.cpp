// Feedforward (21), di*/dt and the voltage feedforward of both designs vs double precision.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "control/feedforward.h"

namespace {

using namespace hinf::ctl;
using hinf::foc::DQ;

// Table 1 with L = 3.59 mH; bases as the app uses them (2^12 ADC counts of the board).
constexpr FeedforwardParams kP{4.3, 3.59e-3, 24.5e-3, 0.157e-3, 1.1e-6, 1.5 * 24.5e-3, 1, 4.0010, 63.46};
constexpr FeedforwardCoeffs kC = make_feedforward_coeffs(kP);
static_assert(kC.ok, "coefficients fit");
// the printed inductance and a 4-pole-pair motor must also fit
static_assert(make_feedforward_coeffs(FeedforwardParams{4.3, 359e-3, 24.5e-3, 0.157e-3, 1.1e-6, 0.03675, 4, 4.0, 63.46}).ok);

constexpr double kW = 65536.0, kA = 4096.0, kJ = 256.0, kQ31 = 2147483648.0;

TEST(Feedforward, CoefficientsAreAccurate) {
  for (double v : {1.0, 0.3, 1e-9, -7.25e-5, 123456.0, 3e8}) {
    const CoefBuild b = make_coef(v);
    ASSERT_TRUE(b.ok) << v;
    EXPECT_NEAR(coef_value(b.c), v, std::fabs(v) * 1.0 / (1 << 29)) << v;  // |m| >= 2^29: relative <= 2^-30
  }
  EXPECT_FALSE(make_coef(1e9).ok);  // would need shift < 1
}

struct Errs {
  double i = 0, di = 0, vpd = 0, vpq = 0, vrd = 0, vrq = 0;
};

TEST(Feedforward, MatchesDouble) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> w(-500, 500), a(-3000, 3000), j(-2e5, 2e5), cur(-0.45, 0.45);
  Errs e;
  const double p = kP.pole_pairs;
  for (int n = 0; n < 200000; ++n) {
    const RefSample r{static_cast<std::int32_t>(std::lround(w(rng) * kW)), static_cast<std::int32_t>(std::lround(a(rng) * kA)),
                      static_cast<std::int32_t>(std::lround(j(rng) * kJ))};
    const double wd = r.omega_Q16_radps / kW, ad = r.domega_Q12_radps2 / kA, jd = r.d2omega_Q8_radps3 / kJ;
    const CurrentRef c = current_reference(r, kC);
    const double i_ref = (kP.F_Nms * wd + kP.J_kgm2 * ad) / kP.KT_NmPerA;  // A
    const double di_ref = (kP.F_Nms * ad + kP.J_kgm2 * jd) / kP.KT_NmPerA;  // A/s
    e.i = std::max(e.i, std::fabs(c.i_ref_pu - i_ref / kP.i_base_A * kQ31));
    e.di = std::max(e.di, std::fabs(c.di_ref_Q16_Aps - di_ref * kW));
    // voltages from the FIXED-point current reference (the quantity the law uses)
    const double i_used = c.i_ref_pu / kQ31 * kP.i_base_A, di_used = c.di_ref_Q16_Aps / kW;
    const DQ im{static_cast<std::int32_t>(std::lround(cur(rng) * kQ31)), static_cast<std::int32_t>(std::lround(cur(rng) * kQ31))};
    const double idA = im.d / kQ31 * kP.i_base_A, iqA = im.q / kQ31 * kP.i_base_A;
    const DQ vp = paper_voltage_ff(r, c, im, kC);
    const double vpd = -kP.L_H * p * wd * iqA;
    const double vpq = kP.R_ohm * i_used + kP.phi_Wb * p * wd + kP.L_H * p * wd * idA + kP.L_H * di_used;
    e.vpd = std::max(e.vpd, std::fabs(vp.d - vpd / kP.v_base_V * kQ31));
    e.vpq = std::max(e.vpq, std::fabs(vp.q - vpq / kP.v_base_V * kQ31));
    const hinf::fx::q31 i0 = im.d;
    const DQ vr = robust_voltage_ff(r, c, i0, kC);
    const double vrd = kP.R_ohm * idA - kP.L_H * p * wd * i_used;
    const double vrq = kP.R_ohm * i_used + kP.phi_Wb * p * wd + kP.L_H * p * wd * idA + kP.L_H * di_used;
    e.vrd = std::max(e.vrd, std::fabs(vr.d - vrd / kP.v_base_V * kQ31));
    e.vrq = std::max(e.vrq, std::fabs(vr.q - vrq / kP.v_base_V * kQ31));
  }
  // Bounds in LSB of Q1.31 (i*, v) and Q16 A/s (di*/dt): one rounding per product (0.5 LSB
  // each, 2..4 products), the 2^-30 relative coefficient error (<= 1 LSB at these magnitudes)
  // and, for the L omega i terms, the Q16 rad/s*pu intermediate (0.5 LSB of it, times the
  // coefficient p L I_base / V_base * 2^15 = 7.4: 3.7 LSB of Q1.31).
  EXPECT_LE(e.i, 2.0);
  EXPECT_LE(e.di, 2.0);
  EXPECT_LE(e.vpd, 5.0);
  EXPECT_LE(e.vpq, 7.0);
  EXPECT_LE(e.vrd, 5.5);
  EXPECT_LE(e.vrq, 7.0);
  std::printf("feedforward max |error| (LSB): i* %.2f (Q1.31 of %.4f A), di*/dt %.2f (Q16 A/s), paper v_d %.2f v_q %.2f, "
              "robust v_d %.2f v_q %.2f (Q1.31 of %.2f V)\n",
              e.i, kP.i_base_A, e.di, e.vpd, e.vpq, e.vrd, e.vrq, kP.v_base_V);
}

// The dead-time current predictor against double precision:
//   i_pred = i + Ts/L (v_now + v_next/2 - 1.5 (R i + p w L J i + p phi w))
// Bound: one rounding of the sum, the roundings of a and e, the mantissas' 2^-20 relative error
// times the terms (|v| <= 0.4 pu): <= 4 LSB of Q1.31 pu (about 8e-9 A); measured 1.5.
constexpr CurrentPredictor kPred = make_current_predictor(kP, 20000.0);
static_assert(kPred.ok, "predictor coefficients fit");
// the printed 359 mH motor with 4 pole pairs fits too
static_assert(make_current_predictor(FeedforwardParams{4.3, 359e-3, 24.5e-3, 0.157e-3, 1.1e-6, 0.03675, 4, 4.0, 63.46}, 20000.0).ok);
TEST(Feedforward, CurrentPredictorMatchesDouble) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> w(-300, 300), cur(-0.45, 0.45), volt(-0.4, 0.4);
  double epr = 0;
  const double Ibase = kP.i_base_A, Vbase = kP.v_base_V, Ts = 1.0 / 20000.0, p = kP.pole_pairs;
  for (int n = 0; n < 100000; ++n) {
    const auto qi = [&](double a) { return static_cast<std::int32_t>(std::llround(a / Ibase * kQ31)); };
    const auto qv = [&](double pu) { return static_cast<std::int32_t>(std::llround(pu * kQ31)); };
    const std::int32_t wq = static_cast<std::int32_t>(std::llround(w(rng) * kW));
    const DQ i{qi(cur(rng)), qi(cur(rng))};
    const DQ vn{qv(volt(rng)), qv(volt(rng))}, vx{qv(volt(rng)), qv(volt(rng))};
    const double id = i.d / kQ31 * Ibase, iq = i.q / kQ31 * Ibase, wd = wq / kW;  // the quantised inputs
    const double vmd = kP.R_ohm * id - p * wd * kP.L_H * iq;
    const double vmq = kP.R_ohm * iq + p * kP.phi_Wb * wd + p * wd * kP.L_H * id;
    const double k = Ts / kP.L_H;
    const double pd = id + k * ((vn.d / kQ31 + vx.d / kQ31 / 2) * Vbase - 1.5 * vmd);
    const double pq = iq + k * ((vn.q / kQ31 + vx.q / kQ31 / 2) * Vbase - 1.5 * vmq);
    const DQ r = predict_current<kPred>(i, vn, vx, wq);
    epr = std::max({epr, std::fabs(r.d - pd / Ibase * kQ31), std::fabs(r.q - pq / Ibase * kQ31)});
  }
  EXPECT_LE(epr, 4.0);
  std::printf("predict_current max error %.2f LSB (bound 4)\n", epr);
  // saturation instead of wrap: a full-scale excess voltage on a full-scale current
  const DQ big = predict_current<kPred>(DQ{2147483000, -2147483000}, DQ{2147483647, -2147483647}, DQ{2147483647, -2147483647}, 0);
  EXPECT_EQ(big.d, 2147483647);
  EXPECT_EQ(big.q, -2147483647);
}

TEST(Feedforward, SaturatesInsteadOfWrapping) {
  const RefSample r{2147483647, 2147483647, 2147483647};
  const CurrentRef c = current_reference(r, kC);
  EXPECT_EQ(c.i_ref_pu, 2147483647);  // huge reference: clamps at +1.0 pu, never wraps negative
  const DQ v = robust_voltage_ff(r, c, 0, kC);
  EXPECT_GT(v.q, 0);
}

}  // namespace
