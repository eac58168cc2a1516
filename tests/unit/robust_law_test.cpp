// The `robust` control law (firmware/control/robust_law.h) against its double-precision golden
// model (golden_robust_law.h), and behaviour tests.
//
// Error measures: every state in LSBs of its OWN format (robust_law.h), and in "Q15 of the
// state's range" as issue 5 asks: 1 Q15 LSB = 2^16 LSB of the int32 format (the format's full
// range is +-2^31 LSB), so "within 4 LSB of Q15" = within 2^18 = 262144 LSB of the format.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <random>

#include "control/motor_ff.h"
#include "units/per_unit.h"
#include "control/feedforward.h"
#include "control/gain_interp.h"
#include "control/reference.h"
#include "control/robust_law.h"
#include "foc/transforms.h"
#include "golden_robust_law.h"
#include "motor/motor_config.h"
#include "tables/robust_gains.h"

namespace {

using namespace hinf;
namespace T = hinf::tables::robust;
using ctl::RobustLaw;
using ctl::RobustState;

constexpr double kIB = hinf::pu::kIBase_A;
constexpr double kVB = hinf::pu::kVBase_V;
constexpr double kTs = 1.0 / board::f_pwm_Hz;
constexpr double k2_31 = 2147483648.0;
// SI value of one LSB of each state: a, b, x3, delta, d, nu_d, nu_q, x5.
const double kLsb[8] = {kIB / k2_31, kIB / k2_31, std::ldexp(1.0, -16), std::ldexp(1.0, -28), std::ldexp(1.0, -15),
                        kVB / k2_31 / motor::L_H, kVB / k2_31 / motor::L_H, std::ldexp(1.0, -24)};
const char* kName[8] = {"a", "b", "x3", "delta", "d", "nu_d", "nu_q", "x5"};
constexpr double kQ15Lsb = 65536.0;  // one Q15 LSB of the format's range, in LSBs of the format
// One compare tick in volts at the nominal bus: duty = compare / ARR (svpwm with period ARR).
constexpr double kTick_V = board::v_bus_nominal_V / board::pwm_arr_ticks;

golden::RobustMotor golden_motor() { return {motor::R_ohm, motor::L_H, motor::phi_Wb, motor::pole_pairs, kTs}; }

// The scheduled gains at omega* (Q16): the firmware's working buffer and the golden model's
// dequantised entries from the SAME interpolated mantissas.
struct Sched {
  std::int32_t interp[T::kEntryCount];
  std::int32_t work[ctl::kRobustWorkWords];
  double si[T::kEntryCount];
};
Sched schedule(std::int32_t omega_Q16) {
  Sched s{};
  std::int64_t x = std::int64_t{omega_Q16} * (std::int64_t{1} << (T::kGridShift - 16));
  x = std::clamp<std::int64_t>(x, T::kGridMantissa[0], T::kGridMantissa[T::kGridPoints - 1]);
  ctl::gain_interp(T::kTable, static_cast<std::int32_t>(x), s.interp);
  ctl::robust_work_from_mantissas(s.interp, s.work);
  for (int e = 0; e < T::kEntryCount; ++e) s.si[e] = std::ldexp(static_cast<double>(s.interp[e]), -T::kEntryShift[e]);
  return s;
}

std::int32_t q31_of(double pu) { return static_cast<std::int32_t>(std::llround(std::clamp(pu, -1.0, 1.0 - 1e-9) * k2_31)); }

void state_to_golden(const RobustState& f, golden::RobustGoldenState& g) {
  const std::int32_t raw[8] = {f.a, f.b, f.x3, f.delta, f.d, f.nu_d, f.nu_q, f.x5};
  for (int i = 0; i < 5; ++i) g.z[i] = raw[i] * kLsb[i];
  g.nu[0] = raw[5] * kLsb[5];
  g.nu[1] = raw[6] * kLsb[6];
  g.x5 = raw[7] * kLsb[7];
  g.theta_turns = std::ldexp(static_cast<double>(f.theta), -63);
  g.theta_turns -= std::floor(g.theta_turns);
}
// |fixed - golden| per state in LSBs of the state's format.
void state_err(const RobustState& f, const golden::RobustGoldenState& g, double* err) {
  const std::int32_t raw[8] = {f.a, f.b, f.x3, f.delta, f.d, f.nu_d, f.nu_q, f.x5};
  const double gv[8] = {g.z[0], g.z[1], g.z[2], g.z[3], g.z[4], g.nu[0], g.nu[1], g.x5};
  for (int i = 0; i < 8; ++i) err[i] = std::abs(raw[i] - gv[i] / kLsb[i]);
}
double angle_err_rad(fx::angle_q32 th, double golden_rad) {
  double d = th * (2.0 * M_PI / 4294967296.0) - golden_rad;
  d -= 2.0 * M_PI * std::round(d / (2.0 * M_PI));
  return std::abs(d);
}

struct Inputs {
  ctl::LawInput fx;
  golden::RobustIn g;
};
Inputs make_inputs(std::int32_t id_pu, std::int32_t iq_pu, ctl::RefSample ref, const Sched& s) {
  const ctl::CurrentRef ir = ctl::current_reference(ref, hinf::ctl::kMotorFeedforward);
  Inputs in{};
  in.fx = ctl::LawInput{foc::DQ{id_pu, iq_pu}, ref, ir, s.work, q31_of(0.57 * 48.0 / kVB), 0};
  in.g = golden::RobustIn{id_pu * kIB / k2_31, iq_pu * kIB / k2_31, ref.omega_Q16_radps / 65536.0,
                          ir.i_ref_pu * kIB / k2_31, ir.di_ref_Q16_Aps / 65536.0};
  return in;
}

// ---- behaviour -----------------------------------------------------------------------------

TEST(RobustLaw, ScheduleMatchesInterpolationAndHoldsI0) {
  for (double w : {-180.0, -37.3, 0.0, 12.5, 44.0, 179.9}) {
    const auto wq = static_cast<std::int32_t>(std::lround(w * 65536.0));
    std::int32_t work[ctl::kRobustWorkWords];
    ctl::robust_schedule(wq, work);
    const Sched s = schedule(wq);
    for (int e = 0; e < ctl::kRobustWorkWords; ++e) EXPECT_EQ(work[e], s.work[e]) << "entry " << e << " at " << w;
    // I0 in pu: the holding current of the table (1 A at standstill, 0.2 A at speed)
    EXPECT_NEAR(work[T::kEntry_I0] * kIB / k2_31, s.si[T::kEntry_I0], 2.0 * kIB / k2_31);
  }
  std::int32_t work[ctl::kRobustWorkWords];
  ctl::robust_schedule(0, work);
  EXPECT_NEAR(work[T::kEntry_I0] * kIB / k2_31, 1.0, 1e-6);  // the design holds 1 A at omega* = 0
  ctl::robust_schedule(static_cast<std::int32_t>(150 * 65536), work);
  // robust.toml run_current_A = 0.2 A; the table's int16 quantisation is <= 2^-16 of 1 A
  EXPECT_NEAR(work[T::kEntry_I0] * kIB / k2_31, 0.2, 2e-5);
}

TEST(RobustLaw, ZeroErrorGivesZeroCorrection) {
  // state zero, measured currents exactly (I0, i*): innovation 0, z_f = 0, U = 0, v = v_ff.
  for (double w : {0.0, 30.0, -90.0}) {
    const auto wq = static_cast<std::int32_t>(std::lround(w * 65536.0));
    const Sched s = schedule(wq);
    const ctl::RefSample ref{wq, 0, 0};
    const ctl::CurrentRef ir = ctl::current_reference(ref, hinf::ctl::kMotorFeedforward);
    RobustLaw law;
    const fx::angle_q32 th0 = law.theta_q32();
    const ctl::LawOutput out =
        law.step(ctl::LawInput{foc::DQ{s.work[T::kEntry_I0], ir.i_ref_pu}, ref, ir, s.work, fx::kQ31Max, 0});
    for (int i = 0; i < 5; ++i) EXPECT_EQ(law.z_filtered()[i], 0) << i;
    EXPECT_EQ(law.u3_Q16_radps(), 0);
    EXPECT_EQ(out.v_pu.d, law.v_ff_pu().d);
    EXPECT_EQ(out.v_pu.q, law.v_ff_pu().q);
    EXPECT_EQ(out.theta_q32, th0);
    EXPECT_EQ(out.omega_e_Q16_radps, wq * motor::pole_pairs);
    law.commit(out.v_pu, false);  // the state update (prediction, theta_hat) happens in commit
    const RobustState& st = law.state();
    EXPECT_EQ(st.a, 0);
    EXPECT_EQ(st.b, 0);
    EXPECT_EQ(st.x3, 0);
    EXPECT_EQ(st.delta, 0);
    EXPECT_EQ(st.d, 0);
    EXPECT_EQ(st.x5, 0);
    // theta advanced by Ts * p * omega*: to 1e-6 rad (increment constant rounded to 5e-10 relative)
    EXPECT_LT(angle_err_rad(law.theta_q32(), kTs * w * motor::pole_pairs), 1e-6);
  }
}

TEST(RobustLaw, NonzeroErrorMovesTheEstimate) {
  // 10 mA of q-current innovation must change z_f (a test that can fail if the gains are dropped).
  const Sched s = schedule(static_cast<std::int32_t>(50 * 65536));
  const ctl::RefSample ref{static_cast<std::int32_t>(50 * 65536), 0, 0};
  const ctl::CurrentRef ir = ctl::current_reference(ref, hinf::ctl::kMotorFeedforward);
  RobustLaw law;
  law.step(ctl::LawInput{foc::DQ{s.work[T::kEntry_I0], ir.i_ref_pu + q31_of(0.01 / kIB)}, ref, ir, s.work, fx::kQ31Max, 0});
  EXPECT_NEAR(law.z_filtered()[1] * kLsb[1], 0.01 * s.si[T::kEntry_Lk22], 1e-6);
  EXPECT_NE(law.u3_Q16_radps(), 0);
}

TEST(RobustLaw, AngleAccumulatorWraps) {
  // 1000 rad/s electrical for 0.2 s = 31.8 turns: theta_hat wraps 31 times and stays within
  // 1e-5 rad of Ts * omega * n mod 2 pi (the increment constant's rounding, 5e-10 relative,
  // gives 1e-7 rad over 200 rad; the rest is the Q16 speed's representation).
  const auto wq = static_cast<std::int32_t>(1000 * 65536 / motor::pole_pairs);
  const Sched s = schedule(wq);
  const ctl::RefSample ref{wq, 0, 0};
  const ctl::CurrentRef ir = ctl::current_reference(ref, hinf::ctl::kMotorFeedforward);
  RobustLaw law;
  int wraps = 0;
  fx::angle_q32 prev = law.theta_q32();
  const int n = 4000;
  for (int k = 0; k < n; ++k) {
    law.step(ctl::LawInput{foc::DQ{s.work[T::kEntry_I0], ir.i_ref_pu}, ref, ir, s.work, fx::kQ31Max, 0});
    law.commit(law.v_ff_pu(), false);
    if (law.theta_q32() < prev) ++wraps;
    prev = law.theta_q32();
  }
  const double w_e = wq / 65536.0 * motor::pole_pairs;
  EXPECT_EQ(wraps, static_cast<int>(std::floor(w_e * kTs * n / (2 * M_PI))));
  EXPECT_LT(angle_err_rad(law.theta_q32(), std::fmod(w_e * kTs * n, 2 * M_PI)), 1e-5);
}

TEST(RobustLaw, AntiWindupObserverSeesTheAppliedVoltage) {
  // Two laws, same inputs; one is committed the request, the other a limited voltage. The
  // stored nu_prev must be v_applied - v_ff exactly, and the prediction that follows must differ
  // exactly as the golden model fed the same applied voltages says.
  const auto wq = static_cast<std::int32_t>(100 * 65536);
  const Sched s = schedule(wq);
  const ctl::RefSample ref{wq, 0, 0};
  RobustLaw a, b;
  golden::GoldenRobustLaw ga(golden_motor()), gb(golden_motor());
  Inputs in = make_inputs(q31_of(0.02 / kIB), q31_of(0.3 / kIB), ref, s);
  const ctl::LawOutput oa = a.step(in.fx);
  b.step(in.fx);
  ga.step(in.g, s.si);
  gb.step(in.g, s.si);
  const foc::DQ lim{oa.v_pu.d / 2, oa.v_pu.q / 2};
  a.commit(oa.v_pu, false);
  b.commit(lim, true);
  EXPECT_EQ(a.state().nu_d, fx::sub_sat(oa.v_pu.d, a.v_ff_pu().d));
  EXPECT_EQ(b.state().nu_q, fx::sub_sat(lim.q, b.v_ff_pu().q));
  EXPECT_NE(a.state().nu_q, b.state().nu_q);
  ga.commit(oa.v_pu.d * kVB / k2_31, oa.v_pu.q * kVB / k2_31);
  gb.commit(lim.d * kVB / k2_31, lim.q * kVB / k2_31);
  const ctl::LawOutput a2 = a.step(in.fx), b2 = b.step(in.fx);
  const golden::RobustOut ga2 = ga.step(in.g, s.si), gb2 = gb.step(in.g, s.si);
  // the fixed-point prediction happens in commit (after the compare write); commit the request
  a.commit(a2.v_pu, false);
  b.commit(b2.v_pu, false);
  ga.commit(ga2.v_d_V, ga2.v_q_V);
  gb.commit(gb2.v_d_V, gb2.v_q_V);
  double ea[8], eb[8];
  state_err(a.state(), ga.s, ea);
  state_err(b.state(), gb.s, eb);
  // two steps without resynchronising: the first step's errors (see RandomSingleSteps) pass
  // through the second correction (Lk) and prediction; bounds about 4x the measured maxima
  const double bound[5] = {100, 100, 20, 100, 200};
  for (int i = 0; i < 5; ++i) {
    EXPECT_LT(ea[i], bound[i]) << kName[i];
    EXPECT_LT(eb[i], bound[i]) << kName[i];
  }
  EXPECT_NE(a.state().a, b.state().a);
}

// ---- golden model: random inputs, one step from identical states -----------------------------

// The law computes its feedforward with a fast path (robust_law.cpp: no term can saturate below
// compile-time bounds of |omega*| and |di*/dt|): it must equal robust_voltage_ff bit for bit for
// ANY input, inside, at and beyond the bounds (full int32 range, saturating terms included).
TEST(RobustLaw, FeedforwardEqualsRobustVoltageFfBitForBit) {
  std::mt19937_64 rng(777);
  const Sched s = schedule(static_cast<std::int32_t>(20 * 65536));
  auto any32 = [&] { return static_cast<std::int32_t>(static_cast<std::uint32_t>(rng())); };
  // magnitudes spread over every octave (the bounds lie near 2^26..2^31), both signs
  auto octave = [&] {
    const int e = static_cast<int>(rng() % 32U);
    const auto v = static_cast<std::int32_t>(rng() % (std::uint64_t{1} << e));
    return (rng() & 1U) != 0U ? -v : v;
  };
  const std::int32_t edges[] = {0, 1, -1, INT32_MAX, INT32_MIN, INT32_MIN + 1, 1 << 26, -(1 << 26), 1 << 27, -(1 << 27),
                                170000000, -170000000, 1 << 30, -(1 << 30), 1160000000, -1160000000};
  int n = 0;
  for (int k = 0; k < 200000; ++k) {
    const int mode = k % 4;
    const std::int32_t w = mode == 0 ? any32() : mode == 3 ? edges[rng() % std::size(edges)] : octave();
    const std::int32_t di = mode == 0 ? any32() : mode == 3 ? edges[rng() % std::size(edges)] : octave();
    const std::int32_t ir = mode == 0 ? any32() : octave();
    const ctl::RefSample ref{w, 0, 0};
    const ctl::CurrentRef iref{ir, di};
    RobustLaw law;
    law.step(ctl::LawInput{foc::DQ{0, 0}, ref, iref, s.work, fx::kQ31Max, 0});
    const foc::DQ want = ctl::robust_voltage_ff(ref, iref, s.work[T::kEntry_I0], hinf::ctl::kMotorFeedforward);
    ASSERT_EQ(law.v_ff_pu().d, want.d) << "w " << w << " di " << di << " i* " << ir;
    ASSERT_EQ(law.v_ff_pu().q, want.q) << "w " << w << " di " << di << " i* " << ir;
    ++n;
  }
  // also at a holding current of the other sign and magnitude (I0 enters w I0 and R I0)
  std::int32_t work[ctl::kRobustWorkWords];
  std::copy(std::begin(s.work), std::end(s.work), work);
  for (const std::int32_t i0 : {INT32_MIN, -(1 << 29), 1 << 29, INT32_MAX}) {
    work[T::kEntry_I0] = i0;
    for (int k = 0; k < 20000; ++k) {
      const ctl::RefSample ref{octave(), 0, 0};
      const ctl::CurrentRef iref{octave(), octave()};
      RobustLaw law;
      law.step(ctl::LawInput{foc::DQ{0, 0}, ref, iref, work, fx::kQ31Max, 0});
      const foc::DQ want = ctl::robust_voltage_ff(ref, iref, i0, hinf::ctl::kMotorFeedforward);
      ASSERT_EQ(law.v_ff_pu().d, want.d);
      ASSERT_EQ(law.v_ff_pu().q, want.q);
      ++n;
    }
  }
  EXPECT_EQ(n, 280000);
}

TEST(RobustLawGolden, RandomSingleSteps) {
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double worst[8] = {}, worst_v = 0, worst_th = 0;
  int compared_v = 0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    const double w = 200.0 * u(rng);  // beyond the grid on both sides: the end point is held
    const auto wq = static_cast<std::int32_t>(std::lround(w * 65536.0));
    const Sched s = schedule(wq);
    const ctl::RefSample ref{wq, static_cast<std::int32_t>(std::lround(300.0 * u(rng) * 4096.0)),
                             static_cast<std::int32_t>(std::lround(2e4 * u(rng) * 256.0))};
    // states and innovations within the magnitudes of the closed loop (the paper-scenario run
    // below reaches a, b 0.9 A right at the start, d 2e4 rad/s^2, nu 6e3 A/s, delta, x5 0.3 rad),
    // kept where no output saturates (saturation is a deliberate difference from the golden model)
    RobustState st{};
    st.a = static_cast<std::int32_t>(std::lround(0.2 * u(rng) / kLsb[0]));
    st.b = static_cast<std::int32_t>(std::lround(0.2 * u(rng) / kLsb[1]));
    st.x3 = static_cast<std::int32_t>(std::lround(20.0 * u(rng) / kLsb[2]));
    st.delta = static_cast<std::int32_t>(std::lround(0.3 * u(rng) / kLsb[3]));
    st.d = static_cast<std::int32_t>(std::lround(1e4 * u(rng) / kLsb[4]));
    st.nu_d = static_cast<std::int32_t>(std::lround(5e3 * u(rng) / kLsb[5]));
    st.nu_q = static_cast<std::int32_t>(std::lround(5e3 * u(rng) / kLsb[6]));
    st.x5 = static_cast<std::int32_t>(std::lround(0.3 * u(rng) / kLsb[7]));
    st.theta = rng();
    RobustLaw law;
    law.set_state(st);
    golden::GoldenRobustLaw g(golden_motor());
    state_to_golden(st, g.s);
    const ctl::CurrentRef ir = ctl::current_reference(ref, hinf::ctl::kMotorFeedforward);
    const double id_A = s.si[T::kEntry_I0] + st.a * kLsb[0] + 0.03 * u(rng);
    const double iq_A = ir.i_ref_pu * kIB / k2_31 + st.b * kLsb[1] + 0.03 * u(rng);
    const Inputs in = make_inputs(q31_of(id_A / kIB), q31_of(iq_A / kIB), ref, s);
    const ctl::LawOutput o = law.step(in.fx);
    const golden::RobustOut go = g.step(in.g, s.si);
    const foc::DQ v_app{o.v_pu.d / 3 * 2, o.v_pu.q};  // a limited d voltage, fed to both
    law.commit(v_app, true);
    g.commit(v_app.d * kVB / k2_31, v_app.q * kVB / k2_31);
    double e[8];
    state_err(law.state(), g.s, e);
    for (int i = 0; i < 8; ++i) worst[i] = std::max(worst[i], e[i]);
    // the request saturates at +-V_base (63 V) in the firmware by design: compared below 0.9 V_base
    if (std::abs(go.v_d_V) < 0.9 * kVB && std::abs(go.v_q_V) < 0.9 * kVB && std::abs(go.v_d_V - g.v_ff_d) < 0.9 * kVB &&
        std::abs(go.v_q_V - g.v_ff_q) < 0.9 * kVB) {
      worst_v = std::max({worst_v, std::abs(o.v_pu.d * kVB / k2_31 - go.v_d_V), std::abs(o.v_pu.q * kVB / k2_31 - go.v_q_V)});
      ++compared_v;
    }
    worst_th = std::max(worst_th, angle_err_rad(law.theta_q32(), 2 * M_PI * g.s.theta_turns));
  }
  std::printf("single step, %d random cases: max error in LSB of each state's format:\n", n);
  for (int i = 0; i < 8; ++i) std::printf("  %-6s %.2f LSB (%.3g SI)\n", kName[i], worst[i], worst[i] * kLsb[i]);
  std::printf("  v      %.3g V (%.3g compare ticks at %.0f V)\n  theta  %.3g rad\n", worst_v, worst_v / kTick_V,
              board::v_bus_nominal_V, worst_th);
  // Bounds (LSB of the state's own format), about 1.5x the measured maxima. Sources: one final
  // rounding per output (0.5 LSB); the working gains (one shift per output row, sized so the
  // largest entry of the row is <= 2^28): a small gain in a row with a large one keeps fewer
  // bits, e.g. K37 (u3 per nu_q) keeps about 13 bits in the u3 row (whose K33 is 17.5 in
  // Q16/Q16), so u3 is within ~22 LSB of Q16 (3.4e-4 rad/s) and that enters a, b, delta through
  // Bz; nu_prev = v_applied - v_ff carries the feedforward's <= 7 LSB (control/feedforward.h).
  const double bound[8] = {40, 40, 6, 32, 6, 8, 8, 3};
  for (int i = 0; i < 8; ++i) EXPECT_LE(worst[i], bound[i]) << kName[i];
  // v below saturation: feedforward (<= 7 LSB) and nu (K rows, whose shift is set by K18/K28 in
  // Q24 rad, so the nu_prev terms keep ~21 bits): measured 0.017 tick in the paper scenario; the
  // bound, 0.05 tick, is far below the 1 tick.
  EXPECT_GT(compared_v, n / 2);
  EXPECT_LT(worst_v, 0.05 * kTick_V);
  EXPECT_LT(worst_th, 1e-7);  // 2^-63 turn accumulator; golden theta is double (1e-16 turn)
}

// ---- golden model: a long recorded-like sequence in closed loop -----------------------------
//
// The law drives a double-precision surface PMSM (true angle, rotor frame, RK4 with 10 substeps
// per period) with the one-period computation delay, the inverse Park advanced by 1.5 Ts, the
// voltage limit 0.57 * 48 V, 12-bit current quantisation, the paper's Fig. 4 scenario: reference
// (31) in rpm (C^2 blends), load (32), perturbation (33) on the measured currents. The start
// is the state after the app's alignment (theta = theta_hat = 0, at rest) at t = 0.3 s. The golden
// model is fed the same inputs and the same applied voltages, and runs FREE (never resynchronised)
// for the whole 9.7 s.
struct Plant {
  double id = 0, iq = 0, w = 0, th = 0;  // rotor frame currents (A), mech speed (rad/s), elec angle (rad)
};
void plant_period(Plant& x, double v_alpha, double v_beta, double t0, double h_total) {
  const double R = motor::R_ohm, L = motor::L_H, phi = motor::phi_Wb, p = motor::pole_pairs, F = motor::F_Nms,
               J = motor::J_kgm2, KT = motor::KT_NmPerA;
  auto f = [&](const Plant& s, double t, Plant& ds) {
    const double c = std::cos(s.th), sn = std::sin(s.th);
    const double vd = c * v_alpha + sn * v_beta, vq = -sn * v_alpha + c * v_beta;
    const double TL = 15e-3 * std::sin(10 * M_PI * t);
    ds.id = (-R * s.id + L * p * s.w * s.iq + vd) / L;
    ds.iq = (-R * s.iq - L * p * s.w * s.id - phi * p * s.w + vq) / L;
    ds.w = (KT * s.iq - F * s.w - TL) / J;
    ds.th = p * s.w;
  };
  const int n = 10;
  const double h = h_total / n;
  for (int i = 0; i < n; ++i) {
    const double t = t0 + i * h;
    Plant k1, k2, k3, k4, y;
    f(x, t, k1);
    y = {x.id + h / 2 * k1.id, x.iq + h / 2 * k1.iq, x.w + h / 2 * k1.w, x.th + h / 2 * k1.th};
    f(y, t + h / 2, k2);
    y = {x.id + h / 2 * k2.id, x.iq + h / 2 * k2.iq, x.w + h / 2 * k2.w, x.th + h / 2 * k2.th};
    f(y, t + h / 2, k3);
    y = {x.id + h * k3.id, x.iq + h * k3.iq, x.w + h * k3.w, x.th + h * k3.th};
    f(y, t + h, k4);
    x.id += h / 6 * (k1.id + 2 * k2.id + 2 * k3.id + k4.id);
    x.iq += h / 6 * (k1.iq + 2 * k2.iq + 2 * k3.iq + k4.iq);
    x.w += h / 6 * (k1.w + 2 * k2.w + 2 * k3.w + k4.w);
    x.th += h / 6 * (k1.th + 2 * k2.th + 2 * k3.th + k4.th);
  }
}

// The drive of one loop: plant, the voltage applied during the current period (computed one
// period earlier, alpha-beta volts), measurement.
struct Loop {
  Plant x;
  double va = 0, vb = 0;
  // Measured dq currents (A) in the frame theta_hat: phases quantised to `lsb` (0: exact),
  // perturbation (33) added on both axes.
  void measure(double theta_hat, double t, double lsb, double& id, double& iq) const {
    const double ca = std::cos(x.th), sa = std::sin(x.th);
    const double ial = ca * x.id - sa * x.iq, ibe = sa * x.id + ca * x.iq;
    double i_a = ial, i_b = -0.5 * ial + 0.8660254037844386 * ibe;
    if (lsb > 0) {
      i_a = std::round(i_a / lsb) * lsb;
      i_b = std::round(i_b / lsb) * lsb;
    }
    const double qal = i_a, qbe = (i_a + 2 * i_b) / std::sqrt(3.0);
    const double wd = 1e-2 * std::cos(0.1 * M_PI * t) * std::exp(-2.0 * t);
    id = std::cos(theta_hat) * qal + std::sin(theta_hat) * qbe + wd;
    iq = -std::sin(theta_hat) * qal + std::cos(theta_hat) * qbe + wd;
  }
  // Runs the plant over [t, t + Ts] with the pending voltage, then takes the new one (dq volts in
  // the frame at theta_out advanced by 1.5 Ts of omega_e, as the app's inverse Park).
  void advance(double t, double theta_out, double omega_e, double vd, double vq) {
    plant_period(x, va, vb, t, kTs);
    const double adv = theta_out + 1.5 * kTs * omega_e;
    va = std::cos(adv) * vd - std::sin(adv) * vq;
    vb = std::sin(adv) * vd + std::cos(adv) * vq;
  }
};
// The firmware's limit (foc::limit_voltage) in double: d priority.
void limit_d(double& vd, double& vq, double vmax) {
  vd = std::clamp(vd, -vmax, vmax);
  const double qm = std::sqrt(vmax * vmax - vd * vd);
  vq = std::clamp(vq, -qm, qm);
}

constexpr auto kProfile = ctl::build_paper31<hinf::pu::kPwmPeriodsPerSecond>(ctl::SpeedUnit::rpm);
static_assert(kProfile.ok, "profile");
constexpr std::uint32_t kN0 = 6000U, kN1 = 200000U;  // 0.3 s .. 10 s

// (1) The firmware law in closed loop with 12-bit current quantisation: the recorded-like
// sequence. At every period the golden model is set to the firmware's state and stepped with
// the same inputs: the per-step error in LSBs of each format.
TEST(RobustLawGolden, PaperScenarioPerStepOnRecordedLikeSequence) {
  ctl::RefCursor cur;
  RobustLaw law;
  golden::GoldenRobustLaw g(golden_motor());
  Loop lp;
  double worst[8] = {}, smax[8] = {}, worst_v = 0;
  double max_w_err = 0, max_ang = 0, max_ang_run = 0, max_id = 0;
  const std::int32_t vmax = q31_of(0.57 * 48.0 / kVB);
  Sched s = schedule(0);
  for (std::uint32_t n = kN0; n < kN1; ++n) {
    const double t = n * kTs;
    const ctl::RefSample ref = ctl::ref_eval(kProfile.profile(), n, cur);
    if (n % 20U == 0U) s = schedule(ref.omega_Q16_radps);  // the main loop's rate (1 ms)
    double id, iq;
    lp.measure(law.theta_q32() * (2 * M_PI / 4294967296.0), t, kIB / 4096.0, id, iq);
    const Inputs in = make_inputs(q31_of(id / kIB), q31_of(iq / kIB), ref, s);
    state_to_golden(law.state(), g.s);
    const ctl::LawOutput o = law.step(in.fx);
    const golden::RobustOut go = g.step(in.g, s.si);
    const foc::VoltageLimitOut lim = foc::limit_voltage(o.v_pu, vmax);
    law.commit(lim.v, lim.limited);
    g.commit(lim.v.d * kVB / k2_31, lim.v.q * kVB / k2_31);
    double e[8];
    state_err(law.state(), g.s, e);
    const RobustState& st = law.state();
    const std::int32_t raw[8] = {st.a, st.b, st.x3, st.delta, st.d, st.nu_d, st.nu_q, st.x5};
    for (int i = 0; i < 8; ++i) {
      worst[i] = std::max(worst[i], e[i]);
      smax[i] = std::max(smax[i], std::abs(static_cast<double>(raw[i])));
    }
    worst_v = std::max({worst_v, std::abs(o.v_pu.d * kVB / k2_31 - go.v_d_V), std::abs(o.v_pu.q * kVB / k2_31 - go.v_q_V)});
    lp.advance(t, o.theta_q32 * (2 * M_PI / 4294967296.0), o.omega_e_Q16_radps / 65536.0, lim.v.d * kVB / k2_31,
               lim.v.q * kVB / k2_31);
    const double ang = angle_err_rad(law.theta_q32(), lp.x.th);
    max_ang = std::max(max_ang, ang);
    if (t >= 0.5) {
      max_w_err = std::max(max_w_err, std::abs(lp.x.w - ref.omega_Q16_radps / 65536.0));
      max_ang_run = std::max(max_ang_run, ang);
      max_id = std::max(max_id, std::abs(lp.x.id));
    }
  }
  std::printf("paper scenario (Fig. 4, 0.3..10 s, %u periods), per step from the firmware's state:\n", kN1 - kN0);
  for (int i = 0; i < 8; ++i)
    std::printf("  %-6s max err %.2f LSB of its format (%.2e Q15 LSB of the format range); max |state| %.3g SI\n", kName[i],
                worst[i], worst[i] / kQ15Lsb, smax[i] * kLsb[i]);
  std::printf("  v request max err %.3g V (%.3g compare ticks)\n", worst_v, worst_v / kTick_V);
  std::printf("closed loop (this test's double-precision plant, NOT the emulator): max speed error after 0.5 s "
              "%.2f rad/s = %.1f rpm; max |theta - theta_hat| %.3f rad (after 0.5 s %.3f rad); max |i_d| after 0.5 s %.3g A\n",
              max_w_err, max_w_err * 60 / (2 * M_PI), max_ang, max_ang_run, max_id);
  // Same bounds as the random single steps (see there), the paper scenario stays inside them.
  const double bound[8] = {40, 40, 6, 32, 6, 8, 8, 3};
  for (int i = 0; i < 8; ++i) EXPECT_LE(worst[i], bound[i]) << kName[i];
  EXPECT_LT(worst_v, 0.05 * kTick_V);  // see RandomSingleSteps
  // The loop must work (guards against a sign or scale error): synchronism held, speed tracked
  // to within 30 rpm (the closed loop reaches about 18 rpm in the emulator).
  EXPECT_LT(max_ang_run, 0.6);
  EXPECT_LT(max_w_err * 60 / (2 * M_PI), 30.0);
}

// (2) Free running: the firmware law and the golden model each close their own loop around an
// identical plant (no current quantisation, so the two loops differ only by the arithmetic);
// the states are compared at every period over the whole scenario, never resynchronised.
TEST(RobustLawGolden, PaperScenarioFreeRunningWithin4LsbOfQ15) {
  ctl::RefCursor cur;
  RobustLaw law;
  golden::GoldenRobustLaw g(golden_motor());
  Loop lf, lg;
  double worst[8] = {}, worst_v = 0, worst_th = 0;
  const std::int32_t vmax = q31_of(0.57 * 48.0 / kVB);
  const double vmax_V = vmax * kVB / k2_31;
  Sched s = schedule(0);
  for (std::uint32_t n = kN0; n < kN1; ++n) {
    const double t = n * kTs;
    const ctl::RefSample ref = ctl::ref_eval(kProfile.profile(), n, cur);
    if (n % 20U == 0U) s = schedule(ref.omega_Q16_radps);
    double id, iq, idg, iqg;
    lf.measure(law.theta_q32() * (2 * M_PI / 4294967296.0), t, 0.0, id, iq);
    lg.measure(2 * M_PI * g.s.theta_turns, t, 0.0, idg, iqg);
    const Inputs in = make_inputs(q31_of(id / kIB), q31_of(iq / kIB), ref, s);
    golden::RobustIn ing = in.g;
    ing.i_d_A = idg;
    ing.i_q_A = iqg;
    const ctl::LawOutput o = law.step(in.fx);
    const golden::RobustOut go = g.step(ing, s.si);
    const foc::VoltageLimitOut lim = foc::limit_voltage(o.v_pu, vmax);
    law.commit(lim.v, lim.limited);
    double gvd = go.v_d_V, gvq = go.v_q_V;
    limit_d(gvd, gvq, vmax_V);
    g.commit(gvd, gvq);
    double e[8];
    state_err(law.state(), g.s, e);
    for (int i = 0; i < 8; ++i) worst[i] = std::max(worst[i], e[i]);
    worst_v = std::max({worst_v, std::abs(lim.v.d * kVB / k2_31 - gvd), std::abs(lim.v.q * kVB / k2_31 - gvq)});
    worst_th = std::max(worst_th, angle_err_rad(o.theta_q32, go.theta_rad));
    lf.advance(t, o.theta_q32 * (2 * M_PI / 4294967296.0), o.omega_e_Q16_radps / 65536.0, lim.v.d * kVB / k2_31,
               lim.v.q * kVB / k2_31);
    lg.advance(t, go.theta_rad, go.omega_e_radps, gvd, gvq);
  }
  std::printf("paper scenario, free running (two closed loops), max |firmware - golden| over %u periods:\n", kN1 - kN0);
  for (int i = 0; i < 8; ++i)
    std::printf("  %-6s %.1f LSB of its format = %.4f Q15 LSB of the format range (%.3g SI)\n", kName[i], worst[i],
                worst[i] / kQ15Lsb, worst[i] * kLsb[i]);
  std::printf("  applied v %.3g V = %.4f compare ticks; theta %.3g rad\n", worst_v, worst_v / kTick_V, worst_th);
  for (int i = 0; i < 8; ++i) EXPECT_LE(worst[i] / kQ15Lsb, 4.0) << kName[i];  // issue 5: 4 LSB of Q15
  EXPECT_LT(worst_v, kTick_V);                                                  // issue 5: 1 compare tick
  EXPECT_LT(worst_th, 1e-4);  // 1e-4 rad moves a 27 V vector by 2.7 mV, a quarter tick
}

}  // namespace
