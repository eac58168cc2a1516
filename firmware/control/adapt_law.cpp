// The `robust_adapt` control law (see adapt_law.h).
#include "control/adapt_law.h"

#include "control/feedforward.h"
#include "control/gain_interp.h"
#include "control/motor_ff.h"
#include "motor/motor_config.h"
#include "tables/robust_adapt_gains.h"
#include "units/per_unit.h"

namespace hinf::ctl {
namespace {

namespace T = hinf::tables::robust_adapt;

// ---- table layout (the robust family's: Az 5x5, Bz 5x3, Lk 5x2, K 3x8, I0; row-major) --------
static_assert(T::kEntryCount == 75U && T::kEntry_Az11 == 0U && T::kEntry_Bz11 == 25U && T::kEntry_Lk11 == 40U &&
                  T::kEntry_K11 == 50U && T::kEntry_I0 == 74U,
              "robust_adapt table entry order as adapt_law.cpp assumes (tools/hinf_gains/src/robust.cpp)");
constexpr std::uint16_t az(int i, int j) { return static_cast<std::uint16_t>(i * 5 + j); }
constexpr std::uint16_t bz(int i, int j) { return static_cast<std::uint16_t>(25 + i * 3 + j); }
constexpr std::uint16_t lk(int i, int j) { return static_cast<std::uint16_t>(40 + i * 2 + j); }
constexpr std::uint16_t kk(int i, int j) { return static_cast<std::uint16_t>(50 + i * 8 + j); }
constexpr std::uint16_t kpos(int i, int j) { return static_cast<std::uint16_t>(50 + j * 3 + i); }  // -K by columns
constexpr std::uint16_t work_pos(std::uint16_t e) {
  return e >= kk(0, 0) && e <= kk(2, 7) ? kpos((e - kk(0, 0)) / 8, (e - kk(0, 0)) % 8) : e;
}
constexpr std::uint16_t kI0 = 74U, kDith = 75U;

constexpr double kTwoPi = 6.283185307179586476925286766559;
constexpr double kTs_s = 1.0 / static_cast<double>(pu::kPwmPeriodsPerSecond);
static_assert(T::kSamplePeriod_ns == static_cast<std::uint32_t>(1e9 * kTs_s + 0.5), "robust_adapt table discretised for this PWM period");

constexpr double p2(int e) {
  double r = 1.0;
  for (int i = 0; i < e; ++i) r *= 2.0;
  for (int i = 0; i > e; --i) r /= 2.0;
  return r;
}
constexpr double dabs(double x) { return x < 0.0 ? -x : x; }
#define HINF_ADAPT_COEF(name, value)                  \
  constexpr CoefBuild name##B = make_coef(value);     \
  static_assert(name##B.ok, #name " coefficient fits"); \
  constexpr Coef name = name##B.c

// Scales: raw per SI unit (robust_law.cpp's; L_d = the motor's L, the table's design inductance).
constexpr double kSA = 2147483648.0 / pu::kIBase_A;
constexpr double kSV = 2147483648.0 / pu::kVBase_V;
constexpr double kSX3 = 65536.0, kSDelta = p2(28), kSD = p2(15), kSX5 = p2(24), kSU3 = 65536.0;
constexpr double kSNu = motor::L_H * kSV;  // A/s, stored as L_d nu
constexpr double kZScale[5] = {kSA, kSA, kSX3, kSDelta, kSD};
constexpr double kBIn[3] = {kSNu, kSNu, kSU3};
constexpr double kKIn[8] = {kSA, kSA, kSX3, kSDelta, kSD, kSNu, kSNu, kSX5};
constexpr double kKOut[3] = {kSNu, kSNu, kSU3};

// Output groups (one shift each): predict rows 0..4, correct rows 5..9, K rows 10..12.
constexpr int kGroups = 13;
struct EntryMap {
  int group;
  double factor;
};
constexpr EntryMap entry_map(int e) {
  if (e < 25) return EntryMap{e / 5, kZScale[e / 5] / kZScale[e % 5]};
  if (e < 40) return EntryMap{(e - 25) / 3, kZScale[(e - 25) / 3] / kBIn[(e - 25) % 3]};
  if (e < 50) return EntryMap{5 + (e - 40) / 2, kZScale[(e - 40) / 2] / kSA};
  if (e < 74) return EntryMap{10 + (e - 50) / 8, kKOut[(e - 50) / 8] / kKIn[(e - 50) % 8]};
  return EntryMap{-1, kSA};
}
struct Work {
  Coef f[75];
  std::uint8_t shift[kGroups];  // output = round(sum / 2^shift); |working mantissa| <= 2^28
  bool in_range[kGroups];       // |round(sum / 2^shift)| <= 2^31 - 1 for every input (see below)
  bool ok;
};
constexpr Work build_work() {
  Work w{};
  w.ok = true;
  double mmax[75] = {};
  for (std::uint32_t k = 0; k < T::kGridPoints; ++k)
    for (std::uint32_t e = 0; e < 75U; ++e) {
      const double m = dabs(static_cast<double>(T::mantissa_at(k * 75U + e)));
      if (m > mmax[e]) mmax[e] = m;
    }
  double gmax[kGroups] = {};
  for (int e = 0; e < 75; ++e) {
    const EntryMap m = entry_map(e);
    if (m.group < 0) continue;
    const double v = mmax[e] * p2(-T::kEntryShift[e]) * m.factor;
    if (v > gmax[m.group]) gmax[m.group] = v;
  }
  for (int g = 0; g < kGroups; ++g) {
    int s = 0;
    if (!(gmax[g] > 0.0)) { w.ok = false; continue; }
    while (s < 62 && gmax[g] * p2(s + 1) <= p2(28)) ++s;
    if (s < 1) w.ok = false;
    w.shift[g] = static_cast<std::uint8_t>(s);
  }
  // the current rows share one shift (the 2x2 solve of the clip and G nu use it for both rows)
  if (w.shift[1] < w.shift[0]) w.shift[0] = w.shift[1];
  w.shift[1] = w.shift[0];
  for (int e = 0; e < 75; ++e) {
    const EntryMap m = entry_map(e);
    const double f = m.group < 0 ? p2(-T::kEntryShift[e]) * m.factor : p2(static_cast<int>(w.shift[m.group]) - T::kEntryShift[e]) * m.factor;
    const CoefBuild c = make_coef(f);
    if (!c.ok) w.ok = false;
    w.f[e] = c.c;
  }
  // A group whose sum of products can never leave the symmetric q31 range needs no saturation:
  // the interpolated mantissa lies between two grid values (gain_interp.h), so |working
  // mantissa| <= mmax |f| + 1/2; with |inputs| <= 2^31 the rounded output is within 2^31 - 1 when
  // sum |working mantissa| <= 2^shift (1 - 2^-20) (margin for the rounding add).
  for (int g = 0; g < kGroups; ++g) {
    double sum = 0.0;
    for (int e = 0; e < 75; ++e)
      if (entry_map(e).group == g) sum += mmax[e] * dabs(coef_value(w.f[e])) + 0.5;
    w.in_range[g] = sum <= p2(w.shift[g]) * (1.0 - p2(-20));
  }
  return w;
}
constexpr Work kWork = build_work();
static_assert(kWork.ok, "robust_adapt table converts to the working format");
constexpr unsigned kS0 = kWork.shift[0];
static_assert(kS0 >= 20U && kS0 <= 30U, "current rows' shift: Az11 ~ 1 is 2^kS0 in the working format");

// ---- compile-time constants of the design file ([adapt], design_R_ohm) ----------------------
constexpr double kRpu = pu::kIBase_A / pu::kVBase_V;  // ohm -> Q1.31 fraction
constexpr double kR0 = motor::R_ohm, kL0 = motor::L_H;
static_assert(T::kAdapt_r_max * kR0 * kRpu < 0.99, "R_hat's clamp fits Q1.31 of V_base / I_base");
constexpr std::int32_t kRhatMin = fx::q31_from_double(T::kAdapt_r_min * kR0 * kRpu);
constexpr std::int32_t kRhatMax = fx::q31_from_double(T::kAdapt_r_max * kR0 * kRpu);
constexpr std::int32_t kRd = fx::q31_from_double(T::kDesignR_ohm * kRpu);
HINF_ADAPT_COEF(kCRd, T::kDesignR_ohm * kRpu);          // v pu per i pu at the design resistance
HINF_ADAPT_COEF(kCR0, kR0 * kRpu);                      // ... at the motor's (identification)
constexpr FeedforwardCoeffs kFf = kMotorFeedforward;    // phi, L_d terms (L_d = the motor's L)
// L_d / Ts in v pu per i pu, and w_e L_d i: v pu per (w_e Q16 * i pu >> 31)
HINF_ADAPT_COEF(kCLdTs, kL0 / kTs_s * kRpu);
HINF_ADAPT_COEF(kCWeL, kL0 * kRpu * 2147483648.0 / 65536.0);
HINF_ADAPT_COEF(kCPhiWe, motor::phi_Wb / pu::kVBase_V * 2147483648.0 / 65536.0);  // v pu per w_e Q16
// R estimator injection frequency (rad/s)
constexpr double kInjW = kTwoPi * T::kAdapt_r_inj_Hz;
// R estimator: filter gain, update gain (pu: Ts / (tau A_pu^2 / 2) per (ed pu * h pu)), start
HINF_ADAPT_COEF(kCRfilt, kTs_s / (T::kAdapt_r_filt_s + kTs_s));
HINF_ADAPT_COEF(kCRupd, kTs_s / (T::kAdapt_r_tau_s * 0.5 * (T::kAdapt_r_inj_A / pu::kIBase_A) * (T::kAdapt_r_inj_A / pu::kIBase_A)));
constexpr std::uint32_t kRStartPeriods = static_cast<std::uint32_t>(5.0 * T::kAdapt_r_filt_s / kTs_s);
// L tracker: dither amplitude (Q1.31 pu) and its inverse, gains per period (Q16.48 per Q3.29)
constexpr double kDithA_pu = T::kAdapt_l_dither_A / pu::kIBase_A;
constexpr std::int32_t kDithA = fx::q31_from_double(kDithA_pu);
HINF_ADAPT_COEF(kCInvDith, 1.0 / kDithA_pu);
HINF_ADAPT_COEF(kCK1, 2.0 * kTs_s / T::kAdapt_l_tau_s * p2(19));
HINF_ADAPT_COEF(kCK2, kTs_s * kTs_s / (T::kAdapt_l_tau_s * T::kAdapt_l_tau_s) * p2(19));
HINF_ADAPT_COEF(kCK1s, 2.0 * kTs_s / T::kAdapt_l_tau_start_s * p2(19));
HINF_ADAPT_COEF(kCK2s, kTs_s * kTs_s / (T::kAdapt_l_tau_start_s * T::kAdapt_l_tau_start_s) * p2(19));
constexpr std::uint32_t kLStartPeriods = static_cast<std::uint32_t>(T::kAdapt_l_start_s / kTs_s + 0.5);
constexpr std::int64_t kGamMin = static_cast<std::int64_t>(p2(48) / T::kAdapt_l_max);
constexpr std::int64_t kGamMax = static_cast<std::int64_t>(p2(48) / T::kAdapt_l_min);
static_assert(T::kAdapt_l_min > 0.26, "gam <= 1 / l_min < 3.9 keeps gam and gc (gam / l_margin) in Q3.29");
HINF_ADAPT_COEF(kCInvMargin, 1.0 / T::kAdapt_l_margin);
HINF_ADAPT_COEF(kCMargin, T::kAdapt_l_margin);
static_assert(1.0 / (T::kAdapt_l_min * T::kAdapt_l_margin) < 3.99, "gc fits Q3.29");
// identification: periods, PI gains (v pu per i pu), dither voltage (v pu)
constexpr std::uint32_t kIdN = static_cast<std::uint32_t>(T::kAdapt_start_id_s / kTs_s + 0.5);
constexpr double kIdWc = kTwoPi * 200.0;  // its current loop's bandwidth (rad/s), robust to any L in the clamps
HINF_ADAPT_COEF(kCIdKp, kL0 * kIdWc * kRpu);
HINF_ADAPT_COEF(kCIdKi, kTs_s * kR0 * kIdWc * kRpu);
constexpr std::int32_t kIdDithV = fx::q31_from_double(T::kAdapt_l_dither_A * kL0 / kTs_s / pu::kVBase_V);
// current limit (Q1.31 pu) and its square (Q2.62), 0.9 of it on the d axis
constexpr std::int32_t kILim = fx::q31_from_double(T::kAdapt_i_lim_A / pu::kIBase_A);
constexpr std::uint64_t kILim2 = static_cast<std::uint64_t>(std::int64_t{kILim} * kILim);
// holding current at rest after a run (the reference has been beyond hold_zero_radps, Q15.16
// rad/s): I0's excess over run_current_A scaled by (stop_hold - run) / (hold - run); its rise
// slewed over 50 ms (Q1.31 pu per period, truncated, + 1 LSB) so the d reference has no step
constexpr std::int32_t kHoldZeroW = static_cast<std::int32_t>(T::kAdapt_hold_zero_radps * 65536.0 + 0.5);
constexpr std::int32_t kRunI0 = fx::q31_from_double(T::kAdapt_run_current_A / pu::kIBase_A);
// Measurement offset estimate for the dead-time compensation's current (see adapt_law.h):
// the zone's half-width (also the innovation's clip) and the clamp per axis in Q1.31 pu; the
// gain per period; the reference speed (electrical, Q15.16 rad/s) below which it decays.
constexpr bool kOffset = T::kAdapt_dt_offset_band_A > 0.0;
constexpr double kOffBand_A = kOffset ? T::kAdapt_dt_offset_band_A : 1.0;
static_assert(!kOffset || (T::kAdapt_dt_offset_band_A < 0.25 * pu::kIBase_A && T::kAdapt_dt_offset_max_A < 0.25 * pu::kIBase_A),
              "dead-time offset band and clamp fit a quarter of the current base");
constexpr std::int32_t kOffBand = fx::q31_from_double(kOffBand_A / pu::kIBase_A);
constexpr std::int32_t kOffMax = fx::q31_from_double(T::kAdapt_dt_offset_max_A / pu::kIBase_A);
constexpr std::int32_t kOffWMin = static_cast<std::int32_t>(T::kAdapt_dt_offset_min_radps * motor::pole_pairs * 65536.0 + 0.5);
HINF_ADAPT_COEF(kCOffInvBand, pu::kIBase_A / kOffBand_A);  // 1 / band per Q1.31 pu (about 530)
HINF_ADAPT_COEF(kCOffGain, T::kAdapt_dt_offset_gain);
// the decay's time constant rounded to a power of two of periods: w_hat -= w_hat >> kOffLeakShift
constexpr unsigned leak_shift(double periods) {
  unsigned s = 0U;
  while (s < 30U && static_cast<double>(1U << (s + 1U)) <= periods * 1.4142135623730951) ++s;
  return s;
}
constexpr unsigned kOffLeakShift = leak_shift(T::kAdapt_dt_offset_leak_s / kTs_s);
static_assert(kOffLeakShift >= 1U, "dt_offset_leak_s is at least 2 periods");
// sqrt(3)/2 in Q1.31 (the phase axes 120 degrees apart)
constexpr std::int32_t kHalfSqrt3 = 1859775393;

constexpr bool kStopHold = T::kAdapt_stop_hold_A > T::kAdapt_hold_current_A;
constexpr double kStopRise_A = kStopHold ? T::kAdapt_stop_hold_A - T::kAdapt_hold_current_A : 0.0;
constexpr std::int32_t kStopSlew = static_cast<std::int32_t>(kStopRise_A / pu::kIBase_A * 2147483648.0 * kTs_s / 0.05) + 1;
HINF_ADAPT_COEF(kCStopHold, kStopHold ? (T::kAdapt_stop_hold_A - T::kAdapt_hold_current_A) / (T::kAdapt_hold_current_A - T::kAdapt_run_current_A) : 1.0);
constexpr std::int32_t kIdLim = fx::q31_from_double(0.9 * T::kAdapt_i_lim_A / pu::kIBase_A);
// governor: x3 (Q16) -> dw Q12 = x3 / tau; its Ts step (Q16); Ts acc (Q16 rad/s); dw Q12 per step Q16
HINF_ADAPT_COEF(kCGovDw, 1.0 / T::kAdapt_gov_tau_s * 4096.0 / 65536.0);
HINF_ADAPT_COEF(kCGovStep, kTs_s / T::kAdapt_gov_tau_s);
constexpr std::int32_t kGovAccTs = static_cast<std::int32_t>(T::kAdapt_gov_acc_radps2 * kTs_s * 65536.0 + 0.5);
HINF_ADAPT_COEF(kCGovStepDw, 1.0 / kTs_s * 4096.0 / 65536.0);
constexpr bool kGovU3 = T::kAdapt_gov_u3_per_s > 0.0;
HINF_ADAPT_COEF(kCGovU3, (kGovU3 ? T::kAdapt_gov_u3_per_s : 1.0) * kSU3 / kSDelta);  // u3 Q16 per delta Q28
// theta and x5 increments (robust_law.cpp's)
constexpr std::int32_t kThetaInc = static_cast<std::int32_t>(kTs_s / kTwoPi * p2(47) + 0.5);
HINF_ADAPT_COEF(kCX5, kTs_s * kSX5 / kSU3);
// delta (Q3.28 rad) -> angle_q32: 2^32 / (2 pi 2^28)
HINF_ADAPT_COEF(kCDeltaAngle, 16.0 / kTwoPi);
#undef HINF_ADAPT_COEF

// The injection over its period of kInjN PWM periods (an integer: then the table repeats
// exactly), Q1.31: A sin at the integer phases k, and A sin, L_d A w_inj cos (v pu) half way
// between k + 1 and k + 2 (the interval the voltage computed at k acts over).
constexpr double sin_turns(double u) {  // sin(2 pi u), u >= 0; folded into [-pi/2, pi/2], Taylor to x^27: error < 1e-16
  constexpr double kPi = 3.14159265358979323846264338327950;
  while (u >= 1.0) u -= 1.0;
  double x = 2.0 * kPi * (u > 0.5 ? u - 1.0 : u);
  if (x > kPi / 2.0) x = kPi - x;
  if (x < -kPi / 2.0) x = -kPi - x;
  double t = x, s = x;
  for (int k = 1; k <= 13; ++k) { t *= -x * x / ((2 * k) * (2 * k + 1)); s += t; }
  return s;
}
constexpr std::uint32_t kInjN = static_cast<std::uint32_t>(static_cast<double>(pu::kPwmPeriodsPerSecond) / T::kAdapt_r_inj_Hz + 0.5);
static_assert(kInjN >= 8U && kInjN <= 400U && static_cast<double>(kInjN) * T::kAdapt_r_inj_Hz == static_cast<double>(pu::kPwmPeriodsPerSecond),
              "r_inj_Hz divides the PWM frequency into 8..400 periods (the injection table)");
struct InjTable {
  std::int32_t a[kInjN];   // A sin(2 pi k / N), Q1.31 pu
  std::int32_t am[kInjN];  // A sin(2 pi (k + 1.5) / N), Q1.31 pu
  std::int32_t dm[kInjN];  // L_d A w_inj cos(2 pi (k + 1.5) / N), Q1.31 V pu
};
constexpr InjTable build_inj() {
  InjTable t{};
  const double a = T::kAdapt_r_inj_A / pu::kIBase_A, d = kL0 * T::kAdapt_r_inj_A * kInjW / pu::kVBase_V;
  for (std::uint32_t k = 0; k < kInjN; ++k) {
    const double u = static_cast<double>(k) / kInjN, um = (k + 1.5) / kInjN;
    t.a[k] = fx::q31_from_double(a * sin_turns(u));
    t.am[k] = fx::q31_from_double(a * sin_turns(um));
    t.dm[k] = fx::q31_from_double(d * sin_turns(um + 0.25));
  }
  return t;
}
constexpr InjTable kInj = build_inj();
// int64 -> Q1.31, saturated (fx::sat_q31's value). CALLED IN INTERRUPT CONTEXT.
inline std::int32_t sat(std::int64_t v) { return fx::sat_q31_fast(v); }
// apply, w_times_i (feedforward.h), fx::add_sat and fx::sub_sat with the result pinned to one
// 32-bit register (fx::pin32; the same value): the compiler then neither multiplies it as a 64-bit
// value nor copies the code that follows a saturation for each of its outcomes.
// CALLED IN INTERRUPT CONTEXT.
inline std::int32_t mulc(std::int32_t x, Coef c) { return fx::pin32(apply(x, c)); }
inline std::int32_t w_i(std::int32_t w_Q16, std::int32_t i_pu) { return fx::pin32(w_times_i(w_Q16, i_pu)); }
inline std::int32_t sadd(std::int32_t a, std::int32_t b) { return fx::pin32(fx::add_sat(a, b)); }
inline std::int32_t ssub(std::int32_t a, std::int32_t b) { return fx::pin32(fx::sub_sat(a, b)); }
// x (Q3.29) * y (any Q) >> 29, rounded, saturated. CALLED IN INTERRUPT CONTEXT.
inline std::int32_t mul29(std::int32_t x, std::int32_t y) { return sat(fx::rshift_round(std::int64_t{x} * y, 29U)); }
// x (Q1.31) * y (any Q) >> 31, rounded. x is never INT32_MIN (every caller's is a saturated or
// clamped value, a sincos output or a constant): then |x y| <= (2^31 - 1) 2^31 and the result is
// within the symmetric q31 range, where a saturation could not act. CALLED IN INTERRUPT CONTEXT.
inline std::int32_t mul31(std::int32_t x, std::int32_t y) {
  fx::detail::fx_check(x != fx::kQ31Min - 1);
  return fx::pin32(static_cast<std::int32_t>(fx::rshift_round(std::int64_t{x} * y, 31U)));
}

// 1 / x for x in Q3.29, x in [2^27, 2^31) (0.25 .. 4): a 32-bit division on x's top bits (relative
// error <= 2^-13), then one Newton step r (2 - x r) (error <= 2^-26 + 2 LSB). Q3.29 out; rounds
// to nearest in the Newton step. No overflow in the stated range. CALLED IN INTERRUPT CONTEXT.
inline std::int32_t recip_q29(std::int32_t x) {
  const auto xs = static_cast<std::uint32_t>(x) >> 13U;                     // Q16, >= 2^14
  const std::int32_t r0 = static_cast<std::int32_t>((0xFFFFFFFFU / xs) << 13U);  // Q29 (2^16 / x in Q16 -> << 13)
  const std::int32_t xr = mul29(x, r0);                                     // ~1, Q29
  return mul29(r0, (std::int32_t{2} << 29) - xr);
}

}  // namespace

// MAIN LOOP ONLY (cold). See adapt_law.h.
[[gnu::cold]] void adapt_schedule(std::int32_t omega_Q16_radps, std::int32_t* work) {
  std::int32_t interp[75];
  gain_interp(T::kTable, omega_to_grid<T::kGridShift>(omega_Q16_radps, T::kGridMantissa[0], T::kGridMantissa[T::kGridPoints - 1U]), interp);
  // Every converted entry stays below 2^31 in magnitude (the interpolated mantissa lies between
  // two grid values), so the rounding shift needs no saturation.
  constexpr bool kFits = [] {
    for (std::uint32_t e = 0; e < 75U; ++e)
      for (std::uint32_t k = 0; k < T::kGridPoints; ++k)
        if (dabs(static_cast<double>(T::mantissa_at(k * 75U + e))) * dabs(static_cast<double>(kWork.f[e].m)) *
                p2(-static_cast<int>(kWork.f[e].shift)) >= 2147483646.0)
          return false;
    return true;
  }();
  static_assert(kFits, "robust_adapt working entries fit int32 without saturation");
  for (std::uint16_t e = 0; e < 75U; ++e) {
    const auto v = static_cast<std::int32_t>(fx::rshift_round(std::int64_t{interp[e]} * kWork.f[e].m, kWork.f[e].shift));
    work[work_pos(e)] = e >= kk(0, 0) && e <= kk(2, 7) ? -v : v;
  }
  // the dither's nu (L_d nu, Q1.31 V pu) for a current change of l_dither_A through Bz11:
  // A 2^kS0 / w(Bz11) (times 1 / gc in the law). One int64 division.
  const std::int64_t b = work[bz(0, 0)];
  work[kDith] = b > 0 ? sat((std::int64_t{kDithA} << kS0) / b) : 0;
}

std::uint32_t AdaptLaw::kIdPeriods() { return kIdN; }

void AdaptLaw::reset() {
  *this = AdaptLaw{};
  r_hat_ = fx::q31_from_double(kR0 * kRpu);
  gam_ = std::int64_t{1} << 48;
  set_gain();
  gc_prev_ = gc_;
}

// L_hat / L_d = 1 / gam (one reciprocal), gc = gam / l_margin and 1 / gc = l_margin / gam for
// the next step. Q3.29; rounds to nearest. CALLED IN INTERRUPT CONTEXT.
inline void AdaptLaw::set_gain() {
  const auto gp = static_cast<std::int32_t>(gam_ >> 19);
  rg_ = recip_q29(gp);
  gc_ = mulc(gp, kCInvMargin);
  rgc_ = mulc(rg_, kCMargin);
}

std::int32_t AdaptLaw::l_rel_q29() const { return rg_; }

// gc (Bz_2x2 x): current Q1.31 pu. Rounds to nearest; saturates. CALLED IN INTERRUPT CONTEXT.
foc::DQ AdaptLaw::g_times(const std::int32_t* g, std::int32_t gc, std::int32_t xd, std::int32_t xq) const {
  const std::int64_t h = std::int64_t{1} << (kS0 - 1U);
  const std::int32_t d = sat((std::int64_t{g[bz(0, 0)]} * xd + std::int64_t{g[bz(0, 1)]} * xq + h) >> kS0);
  const std::int32_t q = sat((std::int64_t{g[bz(1, 0)]} * xd + std::int64_t{g[bz(1, 1)]} * xq + h) >> kS0);
  return foc::DQ{mul29(gc, d), mul29(gc, q)};
}

// z_p(k+1) of the current rows with the 1/L part (Az_ii - 1, Az_i3.., the rotation and u3 terms
// excluded) scaled by gc, the other rows as the table's; i1 = the current at k+1, i2 at k+2 without
// the new command. Working formats (one rounding per row). In two parts: the sums that do not
// depend on u3 (exact int64, each row's u3 term added to them before its rounding gives the same
// value), then the rows with u3, so the current limit's second prediction (another u3) reuses the
// first. CALLED IN INTERRUPT CONTEXT.
AdaptLaw::PredictSums AdaptLaw::predict_sums(const std::int32_t* g, std::int32_t gc, std::int32_t nk_d, std::int32_t nk_q) const {
  constexpr std::int32_t one = std::int32_t{1} << kS0;
  PredictSums p{};
  // (the loops fully unrolled: each row's shift and its 1/L split are compile-time constants,
  // ~110 instructions a prediction fewer on Cortex-M4, isr_icount)
#pragma GCC unroll 5
  for (int i = 0; i < 5; ++i) {
    const unsigned s = kWork.shift[i];
    const std::int64_t h = std::int64_t{1} << (s - 1U);
    std::int64_t fixed = std::int64_t{g[bz(i, 0)]} * nk_d + std::int64_t{g[bz(i, 1)]} * nk_q;
    std::int64_t a = 0;
#pragma GCC unroll 5
    for (int j = 0; j < 5; ++j) {
      // the 1/L part takes Az_ii - 1 (|Az_ii| <= 2^28 in the working format: the difference fits
      // int32, and its product is the int64 sum Az_ii z - 2^kS0 z exactly)
      const std::int32_t gij = i < 2 && j == i ? g[az(i, j)] - one : g[az(i, j)];
      const std::int64_t t = std::int64_t{gij} * zf_[j];
      if (i < 2 && j != 1 - i) {
        a += t;  // the 1/L part
      } else {
        fixed += t;
      }
    }
    if (i < 2) {
      const std::int32_t ad = sat((a + h) >> s);
      p.m[i] = mul29(gc, ad);
      p.f[i] = fixed;
    } else {
      p.f[i] = fixed + a;
    }
  }
  return p;
}

void AdaptLaw::predict(const std::int32_t* g, const PredictSums& p, std::int32_t u3) {
#pragma GCC unroll 5
  for (int i = 0; i < 5; ++i) {
    const unsigned s = kWork.shift[i];
    const std::int64_t h = std::int64_t{1} << (s - 1U);
    const std::int64_t fixed = p.f[i] + std::int64_t{g[bz(i, 2)]} * u3;
    if (i < 2) {
      zn_[i] = sat(std::int64_t{zf_[i]} + ((fixed + h) >> s) + p.m[i]);
    } else {
      // (a row whose range the table bounds skips the saturation, which could not act)
      zn_[i] = kWork.in_range[i] ? static_cast<std::int32_t>((fixed + h) >> s) : sat((fixed + h) >> s);
    }
  }
  const std::int64_t h0 = std::int64_t{1} << (kS0 - 1U);
  const std::int32_t i0 = i0_;
  i1_d_ = sat(std::int64_t{i0} + inj_sc1_ + zn_[0]);
  i1_q_ = sadd(i_ref_, zn_[1]);
  std::int64_t sd = std::int64_t{g[bz(0, 2)]} * u3, sq = std::int64_t{g[bz(1, 2)]} * u3;
#pragma GCC unroll 5
  for (int j = 0; j < 5; ++j) {
    sd += std::int64_t{g[az(0, j)]} * zn_[j];
    sq += std::int64_t{g[az(1, j)]} * zn_[j];
  }
  i2_d_ = sat(std::int64_t{i0} + inj_sc2_ + ((sd + h0) >> kS0));
  i2_q_ = sat(std::int64_t{i_ref_} + ((sq + h0) >> kS0));
}

// The current limit (see adapt_law.h): with the command nu (nu units) the predicted current at
// k+2 is i2 + G nu; beyond i_lim it is clamped (d first, to 0.9 i_lim; q to the rest of the
// circle, one integer square root) and nu solves G nu = i_clamped - i2 (Cramer, one int64
// division: on this path only). Returns whether it clipped; gn is G nu of the command it was
// given (so of the final command when it did not clip). Q1.31 pu; rounds toward zero in the
// division; saturates. CALLED IN INTERRUPT CONTEXT.
bool AdaptLaw::clip(const std::int32_t* g, std::int32_t gc, std::int32_t rgc, std::int32_t& nu_d, std::int32_t& nu_q,
                    foc::DQ& gn) const {
  gn = g_times(g, gc, nu_d, nu_q);
  std::int32_t id2 = sadd(i2_d_, gn.d), iq2 = sadd(i2_q_, gn.q);
  const auto sq = [](std::int32_t v) { return static_cast<std::uint64_t>(std::int64_t{v} * v); };
  // braking: q current against the frame's rotation beyond the regenerative limit
  const bool fwd = w_frame_ >= 0;
  const bool over_brake = fwd ? iq2 < -brake_max_ : iq2 > brake_max_;
  if (!(sq(id2) + sq(iq2) > kILim2) && !over_brake) return false;
  id2 = id2 > kIdLim ? kIdLim : (id2 < -kIdLim ? -kIdLim : id2);
  const auto ql = static_cast<std::int32_t>(fx::isqrt64(kILim2 - sq(id2)));
  iq2 = iq2 > ql ? ql : (iq2 < -ql ? -ql : iq2);
  if (over_brake) iq2 = fwd ? -brake_max_ : brake_max_;
  const std::int64_t rd = std::int64_t{id2} - i2_d_, rq = std::int64_t{iq2} - i2_q_;
  const std::int64_t w00 = g[bz(0, 0)], w01 = g[bz(0, 1)], w10 = g[bz(1, 0)], w11 = g[bz(1, 1)];
  const std::int64_t det = (w00 * w11 - w01 * w10) >> kS0;
  if (det <= 0) return false;  // (never for a table whose Bz11, Bz22 ~ Ts dominate)
  nu_d = mul29(rgc, sat((w11 * rd - w01 * rq) / det));
  nu_q = mul29(rgc, sat((w00 * rq - w10 * rd) / det));
  return true;
}

// The measurement offset estimate w_hat (see adapt_law.h) from this period's innovation r:
// phase j's axis in the law's frame is u_j = (cos p_j, -sin p_j), p_j = theta - j 2 pi / 3; where
// the compensation's current for the interval the innovation covers ([k-1, k], given at k-2) had
// that phase within the band, w_hat += gain (1 - |i_j| / band) clip(r . u_j, +-band) u_j. While
// the law's reference speed we (electrical, Q15.16 rad/s) is below dt_offset_min_radps (a phase
// current lingers near its zero and its innovation is not a crossing's) w_hat decays instead. Q1.31 pu; rounds to nearest per product; w_hat
// clamped to +-dt_offset_max_A per axis (< 2^29: no sum overflows). CALLED IN INTERRUPT CONTEXT.
void AdaptLaw::offset_step(fx::angle_q32 theta, std::int32_t r0, std::int32_t r1, std::int32_t we) {
  if (!(we > kOffWMin || we < -kOffWMin)) {
    off_d_ -= off_d_ >> kOffLeakShift;  // (arithmetic shift: floor; |w_hat| only shrinks)
    off_q_ -= off_q_ >> kOffLeakShift;
    return;
  }
  const fx::SinCos sc = fx::sincos(theta);
  const std::int32_t hc = sc.cos / 2, hs = sc.sin / 2, c3 = mul31(sc.cos, kHalfSqrt3), s3 = mul31(sc.sin, kHalfSqrt3);
  // cos p_j, sin p_j: |.| <= 1, but the rounded halves and products can sum to 2^31: saturated
  const std::int32_t cj[3] = {sc.cos, ssub(s3, hc), ssub(-hc, s3)};
  const std::int32_t sj[3] = {sc.sin, ssub(-hs, c3), ssub(c3, hs)};
  std::int32_t d = off_d_, q = off_q_;
#pragma GCC unroll 1  // (kept a loop: 0.9 KB of code less, a few instructions a phase more)
  for (int j = 0; j < 3; ++j) {
    const std::int32_t ij = ssub(mul31(dt2_d_, cj[j]), mul31(dt2_q_, sj[j]));
    const std::int32_t aj = ij < 0 ? -ij : ij;  // (|ij| <= 2^31 - 1 after sat: no overflow)
    if (aj >= kOffBand) continue;
    const std::int32_t wt = mulc(kOffBand - aj, kCOffInvBand);  // 1 - |i_j| / band, Q1.31
    std::int32_t e = ssub(mul31(r0, cj[j]), mul31(r1, sj[j]));
    e = e > kOffBand ? kOffBand : (e < -kOffBand ? -kOffBand : e);
    const std::int32_t dw = mulc(mul31(wt, e), kCOffGain);
    d += mul31(dw, cj[j]);
    q -= mul31(dw, sj[j]);
  }
  off_d_ = d > kOffMax ? kOffMax : (d < -kOffMax ? -kOffMax : d);
  off_q_ = q > kOffMax ? kOffMax : (q < -kOffMax ? -kOffMax : q);
}

// L tracker: the innovation's correlation with the dither it carries, r0 ~ (gam - gc') A / gc'
// (gc' the gain the law's prediction used): gam_meas = gc' + s r0 gc' / A; second order. Q16.48;
// rounds to nearest per product; clamped. CALLED IN INTERRUPT CONTEXT.
inline void AdaptLaw::l_track(std::int32_t r0) {
  if (n_ <= 2U) return;
  const std::int32_t gp = static_cast<std::int32_t>(gam_ >> 19);
  const std::int32_t m = phi_sgn_ == 0 ? 0 : mulc(mul29(phi_gc_, phi_sgn_ > 0 ? r0 : -r0) >> 2, kCInvDith);  // Q29 (r0 Q31 >> 2)
  const std::int32_t e = sat(std::int64_t{m} + gc_prev_ - gp);
  const bool start = n_ < kLStartPeriods;
  const auto q48 = [](std::int32_t x, Coef c) { return fx::rshift_round(std::int64_t{x} * c.m, c.shift); };
  gam_ += (start ? q48(e, kCK1s) : q48(e, kCK1)) + gdot_;  // (each shift a compile-time constant)
  gdot_ += start ? q48(e, kCK2s) : q48(e, kCK2);
  gam_ = gam_ < kGamMin ? kGamMin : (gam_ > kGamMax ? kGamMax : gam_);
}

// CALLED IN INTERRUPT CONTEXT. See adapt_law.h. Accumulators: <= 8 * 2^28 * 2^31 = 2^62.
LawOutput AdaptLaw::step(const LawInput& in) {
  const std::int32_t* g = in.gains;
  const fx::angle_q32 theta_now = theta_q32();
  const bool shadow = n_ < kIdN;
  // the law's reference: the profile, the governor's while active, 0 during the identification
  std::int32_t w = in.ref.omega_Q16_radps, i_ref = in.i_ref.i_ref_pu, di_ref = in.i_ref.di_ref_Q16_Aps;
  if (shadow) {
    w = i_ref = di_ref = 0;
  } else if (gov_on_) {
    w = w_g_;
    i_ref = mulc(w_g_, kFf.iref_per_w);
    di_ref = mulc(dw_g_, kFf.di_per_dw);
  } else {
    w_g_ = in.ref.omega_Q16_radps;
    dw_g_ = in.ref.domega_Q12_radps2;
  }
  w_ref_in_ = in.ref.omega_Q16_radps;
  i_ref_ = i_ref;
  const std::int32_t we = sat(std::int64_t{w} * motor::pole_pairs);
  we_g_ = we;
  if (g == nullptr) {  // no gains yet: feedforward only, the frame at omega*
    g_ = nullptr;
    w_frame_ = we;
    return LawOutput{foc::DQ{0, 0}, theta_now, we};
  }
  // I0, raised to stop_hold_A while the reference rests at 0 after a run (slewed: no current step)
  ran_ = ran_ || w >= kHoldZeroW || w <= -kHoldZeroW;
  if (kStopHold) {
    const std::int32_t ex = ssub(g[kI0], kRunI0);
    const bool rest = ran_ && w == 0 && in.ref.domega_Q12_radps2 == 0 && ex > 0;
    const std::int32_t to = rest ? mulc(ex, kCStopHold) : 0;
    stop_ex_ = to > stop_ex_ ? (to - stop_ex_ > kStopSlew ? stop_ex_ + kStopSlew : to)
                             : (stop_ex_ - to > kStopSlew ? stop_ex_ - kStopSlew : to);
  }
  i0_ = sadd(g[kI0], stop_ex_);
  const std::int32_t i0 = i0_;
  // the injection at k, k+1, k+2 and the middle of [k+1, k+2] (value and derivative)
  const std::uint32_t k1 = inj_k_ + 1U == kInjN ? 0U : inj_k_ + 1U, k2 = k1 + 1U == kInjN ? 0U : k1 + 1U;
  const std::int32_t inj0 = shadow ? 0 : kInj.a[inj_k_], injm = shadow ? 0 : kInj.am[inj_k_];
  inj_sc1_ = shadow ? 0 : kInj.a[k1];
  inj_sc2_ = shadow ? 0 : kInj.a[k2];
  inj_now_ = inj0;
  // feedforward at the design resistance, the inductive terms with L_hat = L_d / gam
  const std::int32_t rg = rg_;
  const std::int32_t i0m = sadd(i0, injm);
  const std::int32_t dinj = shadow ? 0 : kInj.dm[inj_k_];
  const std::int32_t ld = ssub(dinj, mulc(w_i(w, i_ref), kFf.v_per_wi));
  const std::int32_t lq = sadd(mulc(w_i(w, i0m), kFf.v_per_wi), mulc(di_ref, kFf.v_per_di));
  vff_d_ = sadd(mulc(i0m, kCRd), mul29(rg, ld));
  vff_q_ = sat(std::int64_t{mulc(i_ref, kCRd)} + mulc(w, kFf.v_per_w) + mul29(rg, lq));
  // innovation
  i_meas_d_ = in.i_meas_pu.d;
  i_meas_q_ = in.i_meas_pu.q;
  const std::int32_t r0 = sat(std::int64_t{in.i_meas_pu.d} - i0 - inj0 - zp_[0]);
  const std::int32_t r1 = sat(std::int64_t{in.i_meas_pu.q} - i_ref - zp_[1]);
  // correct
  for (int i = 0; i < 5; ++i) {
    const unsigned s = kWork.shift[5 + i];
    zf_[i] = sat(std::int64_t{zp_[i]} + ((std::int64_t{g[lk(i, 0)]} * r0 + std::int64_t{g[lk(i, 1)]} * r1 + (std::int64_t{1} << (s - 1U))) >> s));
  }
  // gc and 1 / gc of the gam the last commit left (the L tracker runs there)
  const std::int32_t gc = gc_, rgc = rgc_;
  r0_ = r0;
  r1_ = r1;
  const std::int32_t nk_d = mul29(gc, nu_d_), nk_q = mul29(gc, nu_q_);
  // U = -K [z_f; nk; x5] (the K block negated, by columns)
  std::int32_t U[3];
  for (int i = 0; i < 3; ++i) {
    const unsigned s = kWork.shift[10 + i];
    std::int64_t acc = (std::int64_t{1} << (s - 1U)) - 1;
    for (int j = 0; j < 5; ++j) acc += std::int64_t{g[kpos(i, j)]} * zf_[j];
    acc += std::int64_t{g[kpos(i, 5)]} * nk_d + std::int64_t{g[kpos(i, 6)]} * nk_q + std::int64_t{g[kpos(i, 7)]} * x5_;
    U[i] = sat(acc >> s);
  }
  u3_ = shadow ? 0 : U[2];
  const PredictSums ps = predict_sums(g, gc, nk_d, nk_q);
  predict(g, ps, u3_);
  // the command in the plant's units (nu / gc), the dither on d
  std::int32_t nu_d = mul29(rgc, U[0]), nu_q = mul29(rgc, U[1]);
  std::int8_t sgn = 0;
  if (!shadow) {
    lfsr_ = (lfsr_ >> 1U) ^ (static_cast<std::uint32_t>(-static_cast<std::int32_t>(lfsr_ & 1U)) & 0x48000000U);
    sgn = (lfsr_ & 1U) ? 1 : -1;
    const std::int32_t dv = mul29(rgc, g[kDith]);
    nu_d = sadd(nu_d, sgn > 0 ? dv : -dv);
  }
  // the current limit; while limited (or governed) the frame follows the rotor
  clipped_ = false;
  brake_max_ = in.i_brake_max_pu;
  foc::DQ gn{0, 0};  // G nu of the final command: the last clip's when it left nu as it was
  bool have_gn = false;
  if (kILim > 0 && !shadow) {
    clipped_ = clip(g, gc, rgc, nu_d, nu_q, gn);
    have_gn = !clipped_;
    if ((clipped_ || gov_on_) && kGovU3) {
      u3_ = sat(std::int64_t{zf_[2]} * motor::pole_pairs + mulc(zf_[3], kCGovU3));
      predict(g, ps, u3_);
      have_gn = !clip(g, gc, rgc, nu_d, nu_q, gn);
      if (!have_gn) clipped_ = true;
    }
  }
  sgn_ = sgn;
  // resistive compensation (R_hat - R_d) times the interval's predicted mean current
  if (!have_gn) gn = g_times(g, gc, nu_d, nu_q);
  dr_ = ssub(r_hat_, kRd);
  const std::int32_t m_d = sat((std::int64_t{i1_d_} + i2_d_ + gn.d) >> 1), m_q = sat((std::int64_t{i1_q_} + i2_q_ + gn.q) >> 1);
  nu_cmd_d_ = nu_d;
  nu_cmd_q_ = nu_q;
  w_frame_ = sadd(we, u3_);
  for (int i = 0; i < 5; ++i) zp_[i] = zn_[i];
  g_ = g;
  LawOutput out;  // (every field assigned: no zero-fill of the aggregate)
  out.theta_q32 = theta_now;
  out.omega_e_Q16_radps = w_frame_;
  out.has_w_sched = true;  // the gains at the law's own reference (0 while identifying, the governor's)
  out.w_sched_Q16_radps = w;
  if (shadow) {
    out.v_pu = ident_step(in);
  } else {
    out.v_pu = foc::DQ{sat(std::int64_t{vff_d_} + nu_d + mul31(dr_, m_d)), sat(std::int64_t{vff_q_} + nu_q + mul31(dr_, m_q))};
    out.has_i_dt = true;
    out.i_dt_pu = kOffset ? foc::DQ{ssub(m_d, off_d_), ssub(m_q, off_q_)} : foc::DQ{m_d, m_q};
    dt0_d_ = out.i_dt_pu.d;
    dt0_q_ = out.i_dt_pu.q;
  }
  return out;
}

// Start-up identification, step (see adapt_law.h): PI current loop to (I0, 0), +-dither on v_d.
// Q1.31 pu; rounds to nearest per product; saturates. CALLED IN INTERRUPT CONTEXT.
foc::DQ AdaptLaw::ident_step(const LawInput& in) {
  const std::int32_t i0 = g_[kI0];
  id_ed_ = ssub(i0, in.i_meas_pu.d);
  id_eq_ = fx::neg_sat(in.i_meas_pu.q);
  lfsr_ = (lfsr_ >> 1U) ^ (static_cast<std::uint32_t>(-static_cast<std::int32_t>(lfsr_ & 1U)) & 0x48000000U);
  const std::int8_t sgn = (lfsr_ & 1U) ? 1 : -1;
  // the dither acting over [k-1, k] is the one computed two steps ago
  if (n_ >= 3U) {
    const std::int64_t di = std::int64_t{in.i_meas_pu.d} - id_ip_;
    id_sdi_ += id_dith_[1] > 0 ? di : -di;
    ++id_ndi_;
  }
  id_dith_[1] = id_dith_[0];
  id_dith_[0] = sgn;
  id_ip_ = in.i_meas_pu.d;
  w_frame_ = 0;
  return foc::DQ{sat(std::int64_t{mulc(i0, kCR0)} + mulc(id_ed_, kCIdKp) + id_xd_ + (sgn > 0 ? kIdDithV : -kIdDithV)),
                 sadd(mulc(id_eq_, kCIdKp), id_xq_)};
}

// Start-up identification, commit: the integrators, the sums, and at the end R_hat = sum v / sum i
// (the last two thirds) and gam = sum(s di) / (N A) (two int64 divisions, once). Q1.31 pu, gam
// Q16.48; rounds toward zero in the divisions; clamps. CALLED IN INTERRUPT CONTEXT.
void AdaptLaw::ident_commit(std::int32_t v_app_d) {
  id_xd_ = sadd(id_xd_, mulc(id_ed_, kCIdKi));
  id_xq_ = sadd(id_xq_, mulc(id_eq_, kCIdKi));
  if (n_ >= kIdN / 3U) {
    id_sv_ += std::int64_t{v_app_d} - (id_dith_[0] > 0 ? kIdDithV : -kIdDithV);
    id_si_ += id_ip_;
  }
  ++n_;
  if (n_ != kIdN) return;
  // R_pu = sv / si in Q1.31: (sv 2^20) / (si 2^-11) (|sv| < 2^43, si < 2^43: no overflow)
  if ((id_si_ >> 11) > 0) {
    const std::int64_t r = (id_sv_ * (std::int64_t{1} << 20)) / (id_si_ >> 11);
    r_hat_ = r < kRhatMin ? kRhatMin : (r > kRhatMax ? kRhatMax : static_cast<std::int32_t>(r));
  }
  // gam = L_d / L = sum(s di) / (N A): Q16.48 = (S 2^29 / (N A)) 2^19 (|S| < 2^34)
  if (id_ndi_ > 0U && id_sdi_ > 0) {
    const std::int64_t gq29 = (id_sdi_ * (std::int64_t{1} << 29)) / (std::int64_t{id_ndi_} * kDithA);
    const std::int64_t gq48 = gq29 * (std::int64_t{1} << 19);
    gam_ = gq48 < kGamMin ? kGamMin : (gq48 > kGamMax ? kGamMax : gq48);
  }
  set_gain();
  gc_prev_ = gc_;
  gdot_ = 0;
  gov_on_ = true;  // the reference returns from 0 to omega* at gov_acc
  w_g_ = dw_g_ = 0;
  have_prev_ = false;
}

// CALLED IN INTERRUPT CONTEXT. See adapt_law.h.
void AdaptLaw::commit(foc::DQ v_applied_pu, bool limited) {
  if (g_ == nullptr) {
    theta_ += static_cast<std::uint64_t>(std::int64_t{w_frame_} * kThetaInc);
    return;
  }
  const bool shadow = n_ < kIdN;
  // the applied nu: the command, or (I + H)^-1 e, e = v - v_ff - v_R, H x = (dR / 2) G x
  if (!limited && !shadow) {
    nu_d_ = nu_cmd_d_;
    nu_q_ = nu_cmd_q_;
  } else {
    // v_R of the step's prediction (i1, i2 are saturated: their mean is within the symmetric range)
    const std::int32_t vr_d = mul31(dr_, static_cast<std::int32_t>((std::int64_t{i1_d_} + i2_d_) >> 1));
    const std::int32_t vr_q = mul31(dr_, static_cast<std::int32_t>((std::int64_t{i1_q_} + i2_q_) >> 1));
    const std::int32_t ed = sat(std::int64_t{v_applied_pu.d} - vff_d_ - vr_d), eq = sat(std::int64_t{v_applied_pu.q} - vff_q_ - vr_q);
    const auto H = [&](std::int32_t xd, std::int32_t xq) {
      const foc::DQ gx = g_times(g_, gc_, xd, xq);
      return foc::DQ{mul31(dr_, gx.d >> 1), mul31(dr_, gx.q >> 1)};
    };
    const foc::DQ h1 = H(ed, eq);
    const foc::DQ h2 = H(h1.d, h1.q);
    nu_d_ = sat(std::int64_t{ed} - h1.d + h2.d);
    nu_q_ = sat(std::int64_t{eq} - h1.q + h2.q);
  }
  if (shadow) {
    ident_commit(v_applied_pu.d);
    return;
  }
  // the L tracker on this step's innovation; its gam acts from the next step (gc, 1 / gc computed
  // here, after the compare write)
  l_track(r0_);
  gc_prev_ = gc_;
  set_gain();
  phi_sgn_ = dith_sgn_;  // the dither applied during the next interval: the next innovation carries it
  phi_gc_ = dith_gc_;
  dith_sgn_ = sgn_;
  dith_gc_ = gc_prev_;
  // the measurement offset (this step's innovation; its w_hat acts from the next step)
  if (kOffset && n_ > kIdN + 2U) offset_step(theta_q32(), r0_, r1_, we_g_);
  dt2_d_ = dt1_d_;
  dt2_q_ = dt1_q_;
  dt1_d_ = dt0_d_;
  dt1_q_ = dt0_q_;
  theta_ += static_cast<std::uint64_t>(std::int64_t{w_frame_} * kThetaInc);
  x5_ = sadd(x5_, mulc(u3_, kCX5));
  ++n_;
  inj_k_ = inj_k_ + 1U == kInjN ? 0U : inj_k_ + 1U;
  // R estimator: the d voltage residual over [k-1, k] (the voltage computed two periods ago acted
  // then), u_d = v - L_hat di/dt + w L_hat i_q, filtered with the current and the injection; its
  // correlation with the injection is (R - R_hat) times the injected current
  const std::int32_t rg = rg_;
  if (have_prev_) {
    const std::int32_t ib_d = sat((std::int64_t{i_meas_d_} + i_prev_d_) >> 1), ib_q = sat((std::int64_t{i_meas_q_} + i_prev_q_) >> 1);
    const std::int32_t ldi = mulc(ssub(i_meas_d_, i_prev_d_), kCLdTs);
    const std::int32_t lwi = mulc(w_i(w_frame_prev_, ib_q), kCWeL);
    const std::int32_t u_d = sadd(v_prev2_d_, mul29(rg, ssub(lwi, ldi)));
    e_d_f_ = sadd(e_d_f_, mulc(ssub(u_d, e_d_f_), kCRfilt));
    i_d_f_ = sadd(i_d_f_, mulc(ssub(ib_d, i_d_f_), kCRfilt));
    w_r_f_ = sadd(w_r_f_, mulc(ssub(w_rot_prev_, w_r_f_), kCRfilt));
    h_f_ = sadd(h_f_, mulc(sat(((std::int64_t{inj_now_} + inj_prev_) >> 1) - h_f_), kCRfilt));
    if (n_ > kIdN + kRStartPeriods) {
      // (less the back-EMF along the observer's angle error: phi w sin(delta))
      const std::int32_t sn = fx::sincos(static_cast<fx::angle_q32>(static_cast<std::uint32_t>(mulc(zf_[3], kCDeltaAngle)))).sin;
      const std::int32_t emf = mul31(sn, mulc(w_r_f_, kCPhiWe));
      const std::int32_t ed = sat(std::int64_t{e_d_f_} - mul31(r_hat_, i_d_f_) + emf);
      const std::int32_t dr = mulc(mul31(ed, h_f_), kCRupd);
      const std::int32_t r = sadd(r_hat_, dr);
      r_hat_ = r < kRhatMin ? kRhatMin : (r > kRhatMax ? kRhatMax : r);
    }
  }
  i_prev_d_ = i_meas_d_;
  i_prev_q_ = i_meas_q_;
  have_prev_ = true;
  v_prev2_d_ = v_prev_d_;
  v_prev2_q_ = v_prev_q_;
  v_prev_d_ = v_applied_pu.d;
  v_prev_q_ = v_applied_pu.q;
  w_frame_prev_ = w_frame_;
  inj_prev_ = inj_now_;
  w_rot_prev_ = sat(std::int64_t{we_g_} + std::int64_t{zf_[2]} * motor::pole_pairs);
  // governor: while limited the reference follows the estimated speed; then it returns to omega*
  // at gov_acc and hands over when it is there
  const bool lim_now = clipped_ || limited;
  if (lim_now) {
    gov_on_ = true;
    dw_g_ = mulc(zf_[2], kCGovDw);
    w_g_ = sadd(w_g_, mulc(zf_[2], kCGovStep));
  } else if (gov_on_) {
    std::int64_t st = std::int64_t{w_ref_in_} - w_g_;
    st = st > kGovAccTs ? kGovAccTs : (st < -kGovAccTs ? -kGovAccTs : st);
    dw_g_ = mulc(static_cast<std::int32_t>(st), kCGovStepDw);
    w_g_ = sadd(w_g_, static_cast<std::int32_t>(st));
    if (w_g_ == w_ref_in_) gov_on_ = false;
  }
}

}  // namespace hinf::ctl
