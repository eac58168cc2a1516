// The `robust` control law (see robust_law.h).
#include "control/robust_law.h"

#include "control/feedforward.h"
#include "control/gain_interp.h"
#include "control/motor_ff.h"
#include "control/motor_limits.h"
#include "motor/motor_config.h"
#include "tables/robust_gains.h"
#include "units/per_unit.h"

namespace hinf::ctl {
namespace {

namespace T = hinf::tables::robust;

// ---- table layout (the tool's order: Az 5x5, Bz 5x3, Lk 5x2, K 3x8, I0; row-major) ----------
static_assert(T::kEntryCount == kRobustWorkWords, "robust table has 75 entries");
static_assert(T::kEntry_Az11 == 0U && T::kEntry_Az55 == 24U && T::kEntry_Bz11 == 25U && T::kEntry_Bz53 == 39U &&
                  T::kEntry_Lk11 == 40U && T::kEntry_Lk52 == 49U && T::kEntry_K11 == 50U && T::kEntry_K38 == 73U &&
                  T::kEntry_I0 == 74U,
              "robust table entry order as robust_law.cpp assumes (tools/hinf_gains/src/robust.cpp)");
constexpr std::uint16_t az(int i, int j) { return static_cast<std::uint16_t>(i * 5 + j); }
constexpr std::uint16_t bz(int i, int j) { return static_cast<std::uint16_t>(25 + i * 3 + j); }
constexpr std::uint16_t lk(int i, int j) { return static_cast<std::uint16_t>(40 + i * 2 + j); }
constexpr std::uint16_t kk(int i, int j) { return static_cast<std::uint16_t>(50 + i * 8 + j); }
// Position of K(i, j) in the WORKING buffer: the K block is stored by columns (the three rows'
// entries of one column next to each other), the other entries where the table has them.
constexpr std::uint16_t kpos(int i, int j) { return static_cast<std::uint16_t>(50 + j * 3 + i); }
constexpr std::uint16_t work_pos(std::uint16_t e) {
  return e >= kk(0, 0) && e <= kk(2, 7) ? kpos((e - kk(0, 0)) / 8, (e - kk(0, 0)) % 8) : e;
}
constexpr std::uint16_t kI0 = 74U;

constexpr double kTwoPi = 6.283185307179586476925286766559;
constexpr double kTs_s = 1.0 / static_cast<double>(pu::kPwmPeriodsPerSecond);
static_assert(T::kSamplePeriod_ns == static_cast<std::uint32_t>(1e9 * kTs_s + 0.5),
              "robust table discretised for this PWM period");

constexpr double p2(int e) {
  double r = 1.0;
  for (int i = 0; i < e; ++i) r *= 2.0;
  for (int i = 0; i > e; --i) r /= 2.0;
  return r;
}
constexpr double dabs(double x) { return x < 0.0 ? -x : x; }

// Scales: raw per SI unit.
constexpr double kSA = 2147483648.0 / pu::kIBase_A;               // a, b, y: Q1.31 pu of I_base
constexpr double kSX3 = p2(static_cast<int>(kRobustX3Frac));       // rad/s
constexpr double kSDelta = p2(static_cast<int>(kRobustDeltaFrac)); // rad
constexpr double kSD = p2(static_cast<int>(kRobustDFrac));         // rad/s^2
constexpr double kSNu = motor::L_H * 2147483648.0 / pu::kVBase_V; // A/s (stored as L nu, V pu)
constexpr double kSX5 = p2(static_cast<int>(kRobustX5Frac));       // rad
constexpr double kSU3 = p2(static_cast<int>(kRobustU3Frac));       // rad/s
constexpr double kZScale[5] = {kSA, kSA, kSX3, kSDelta, kSD};
constexpr double kBIn[3] = {kSNu, kSNu, kSU3};
constexpr double kKIn[8] = {kSA, kSA, kSX3, kSDelta, kSD, kSNu, kSNu, kSX5};
constexpr double kKOut[3] = {kSNu, kSNu, kSU3};

// Output groups (one common shift each): predict rows 0..4, correct rows 5..9, K rows 10..12.
constexpr int kGroups = 13;
struct EntryMap {
  int group;      // -1 for I0
  double factor;  // out scale / in scale
};
constexpr EntryMap entry_map(int e) {
  if (e < 25) return EntryMap{e / 5, kZScale[e / 5] / kZScale[e % 5]};
  if (e < 40) return EntryMap{(e - 25) / 3, kZScale[(e - 25) / 3] / kBIn[(e - 25) % 3]};
  if (e < 50) return EntryMap{5 + (e - 40) / 2, kZScale[(e - 40) / 2] / kSA};
  if (e < 74) return EntryMap{10 + (e - 50) / 8, kKOut[(e - 50) / 8] / kKIn[(e - 50) % 8]};
  return EntryMap{-1, kSA};
}

// Working format, built at compile time from the generated table (its shifts and the largest
// mantissa of every entry over the grid).
struct Work {
  Coef f[kRobustWorkWords];        // working mantissa = round(table mantissa * f)
  bool use[kRobustWorkWords];      // entry takes part in the step
  std::uint8_t shift[kGroups];     // output = round(sum / 2^shift)
  bool in_range[kGroups];          // |round(sum / 2^shift)| <= 2^31 - 1 for every input (see below)
  bool ok;
};
constexpr Work build_work() {
  Work w{};
  w.ok = true;
  double mmax[kRobustWorkWords] = {};
  for (std::uint32_t k = 0; k < T::kGridPoints; ++k)
    for (std::uint32_t e = 0; e < kRobustWorkWords; ++e) {
      const double m = dabs(static_cast<double>(T::mantissa_at(k * kRobustWorkWords + e)));
      if (m > mmax[e]) mmax[e] = m;
    }
  // largest working magnitude per group (before the row shift)
  double gmax[kGroups] = {};
  for (int e = 0; e < kRobustWorkWords; ++e) {
    const EntryMap m = entry_map(e);
    if (m.group < 0) continue;
    const double v = mmax[e] * p2(-T::kEntryShift[e]) * m.factor;
    if (v > gmax[m.group]) gmax[m.group] = v;
  }
  for (int g = 0; g < kGroups; ++g) {
    int s = 0;  // largest s with gmax * 2^s <= 2^28
    if (!(gmax[g] > 0.0)) { w.ok = false; continue; }
    while (s < 62 && gmax[g] * p2(s + 1) <= p2(28)) ++s;
    while (s > 0 && gmax[g] * p2(s) > p2(28)) --s;
    if (s < 1 || gmax[g] * p2(s) > p2(28)) w.ok = false;
    w.shift[g] = static_cast<std::uint8_t>(s);
  }
  for (int e = 0; e < kRobustWorkWords; ++e) {
    const EntryMap m = entry_map(e);
    const double f = m.group < 0 ? p2(-T::kEntryShift[e]) * m.factor
                                 : p2(static_cast<int>(w.shift[m.group]) - T::kEntryShift[e]) * m.factor;
    const CoefBuild c = make_coef(f);
    // an entry whose working value never reaches half an LSB (or that is zero everywhere) is left out
    w.use[e] = mmax[e] > 0.0 && mmax[e] * f >= 0.5;
    if (w.use[e] && !c.ok) w.ok = false;
    w.f[e] = w.use[e] ? c.c : Coef{0, 1U};
  }
  // A group whose sum of products can never leave the symmetric q31 range needs no saturation:
  // the interpolated mantissa lies between two grid values (|m| <= mmax, gain_interp.h), so
  // |working mantissa| <= mmax |f| + 1/2; with |inputs| <= 2^31 the rounded output is within
  // 2^31 - 1 when sum |working mantissa| <= 2^shift (1 - 2^-20) (margin for the rounding add).
  for (int g = 0; g < kGroups; ++g) {
    double sum = 0.0;
    for (int e = 0; e < kRobustWorkWords; ++e) {
      if (entry_map(e).group != g || !w.use[e]) continue;
      sum += mmax[e] * dabs(coef_value(w.f[e])) + 0.5;
    }
    w.in_range[g] = sum <= p2(w.shift[g]) * (1.0 - p2(-20));
  }
  return w;
}
constexpr Work kWork = build_work();
static_assert(kWork.ok, "robust table converts to the working format (row shifts 1..62, |f| < 2^29)");
static_assert(kWork.use[kI0], "robust table has a holding current");

// theta_hat increment per Q16 rad/s (electrical): Ts / (2 pi) * 2^63 / 2^16. Rounded; relative
// error <= 5e-10.
constexpr double kThetaIncD = kTs_s / kTwoPi * p2(47);
static_assert(kThetaIncD < 2147483647.0 && kThetaIncD > 1073741824.0, "theta increment fits int32 with precision");
constexpr std::int32_t kThetaInc = static_cast<std::int32_t>(kThetaIncD + 0.5);
// x5 += Ts u3: Q16 rad/s -> Q24 rad.
constexpr CoefBuild kX5IncB = make_coef(kTs_s * kSX5 / kSU3);
static_assert(kX5IncB.ok, "x5 increment coefficient");
constexpr Coef kX5Inc = kX5IncB.c;

// int64 -> q31, saturating to the symmetric range: the same result as fx::sat_q31, written as
// "the high word is the sign of the low word" so the fast path is one compare on Cortex-M4.
// The empty asm statement (no instruction, no effect on the value) pins the result to one 32-bit
// register, so the compiler multiplies it as a sign-extended int32 (SMLAL) instead of keeping
// the 64-bit pair of the saturation and doing a 64 x 64 multiply.
inline std::int32_t reg32(std::int64_t v) {
  const auto lo = static_cast<std::int32_t>(static_cast<std::uint32_t>(static_cast<std::uint64_t>(v) & 0xFFFFFFFFU));
  const auto hi = static_cast<std::int32_t>(v >> 32);
  std::int32_t x = lo;
  if (__builtin_expect(hi != (lo >> 31) || lo == fx::kQ31Min - 1, 0)) x = v < 0 ? fx::kQ31Min : fx::kQ31Max;
  asm("" : "+r"(x));
  return x;
}

template <std::uint16_t E>
inline void mac(std::int64_t& acc, const std::int32_t* g, std::int32_t z) {
  if constexpr (kWork.use[E]) acc += std::int64_t{g[E]} * z;
}
// The accumulator of group G starts at the rounding constant 2^(shift-1), so the output is a
// plain arithmetic shift: round(sum / 2^shift), ties up, identical to fx::rshift_round.
template <int G>
inline constexpr std::int64_t acc_init() {
  return std::int64_t{1} << (kWork.shift[G] - 1U);
}
template <int G>
inline std::int64_t out_round(std::int64_t acc) {
  return acc >> kWork.shift[G];
}

// z_f,i = z_p,i + Lk_i r. CALLED IN INTERRUPT CONTEXT.
template <int I>
inline std::int32_t correct(std::int32_t zp, const std::int32_t* g, std::int32_t r0, std::int32_t r1) {
  std::int64_t acc = acc_init<5 + I>();
  mac<lk(I, 0)>(acc, g, r0);
  mac<lk(I, 1)>(acc, g, r1);
  return reg32(zp + out_round<5 + I>(acc));
}
// Column J of -K times input z into the three control accumulators (the K block is stored by
// columns and negated, see robust_work_from_mantissas). CALLED IN INTERRUPT CONTEXT.
template <int J>
inline void k_col(std::int64_t* u, const std::int32_t* g, std::int32_t z) {
  if constexpr (kWork.use[kk(0, J)]) u[0] += std::int64_t{g[kpos(0, J)]} * z;
  if constexpr (kWork.use[kk(1, J)]) u[1] += std::int64_t{g[kpos(1, J)]} * z;
  if constexpr (kWork.use[kk(2, J)]) u[2] += std::int64_t{g[kpos(2, J)]} * z;
}
// U_i = -round(S / 2^s), S = K_i [z_f; nu_prev; x5]: -floor((S + 2^(s-1)) / 2^s) =
// floor((-S + 2^(s-1) - 1) / 2^s) exactly, so the accumulator of -K starts at 2^(s-1) - 1 and the
// output is its plain shift (the same value as negating the rounded sum, ties up).
template <int I>
inline constexpr std::int64_t k_init() {
  return acc_init<10 + I>() - 1;
}
// z_p,i = Az_i z_f + Bz_i [nu_prev; u3]; rows whose range the table bounds (Work::in_range) skip
// the saturation, which could not act. CALLED IN INTERRUPT CONTEXT.
template <int I>
inline std::int32_t predict(const std::int32_t* g, const std::int32_t* zf, std::int32_t nd, std::int32_t nq,
                            std::int32_t u3) {
  std::int64_t acc = acc_init<I>();
  mac<az(I, 0)>(acc, g, zf[0]);
  mac<az(I, 1)>(acc, g, zf[1]);
  mac<az(I, 2)>(acc, g, zf[2]);
  mac<az(I, 3)>(acc, g, zf[3]);
  mac<az(I, 4)>(acc, g, zf[4]);
  mac<bz(I, 0)>(acc, g, nd);
  mac<bz(I, 1)>(acc, g, nq);
  mac<bz(I, 2)>(acc, g, u3);
  if constexpr (kWork.in_range[I]) {
    return static_cast<std::int32_t>(out_round<I>(acc));  // cannot leave the range (build_work)
  } else {
    return reg32(out_round<I>(acc));
  }
}

// ---- the regenerative limit (RobustLaw::kLimitsBraking) --------------------------------------
// One row of the state prediction, Az_i z + Bz_i [nu_d; nu_q; u3], with every entry read (an entry
// left out of the step is 0 in the working buffer). Rounds to nearest; saturates. CALLED IN
// INTERRUPT CONTEXT (the cold path only).
constexpr std::uint8_t kPredictShift[5] = {kWork.shift[0], kWork.shift[1], kWork.shift[2], kWork.shift[3], kWork.shift[4]};
std::int32_t predict_row(const std::int32_t* g, int i, const std::int32_t* z, std::int32_t nd, std::int32_t nq,
                         std::int32_t u3) {
  const unsigned sh = kPredictShift[i];
  std::int64_t acc = std::int64_t{1} << (sh - 1U);
  for (int j = 0; j < 5; ++j) acc += std::int64_t{g[az(i, j)]} * z[j];
  acc += std::int64_t{g[bz(i, 0)]} * nd + std::int64_t{g[bz(i, 1)]} * nq + std::int64_t{g[bz(i, 2)]} * u3;
  return fx::sat_q31(acc >> sh);
}
// |b_lim - b_2| < 2^33 shifted by the q row's shift stays below 2^63.
static_assert(kWork.shift[1] <= 29U, "brake_clip: the q row's shift fits the int64 quotient");

// The q command nu_q made at k (applied over k+1 .. k+2) gives at k+2 the q current i* + b_2,
// b_2 = [Az (Az z_f + Bz [nu_prev; u3]) + Bz [nu; u3]]_q (this period's u3 and i* held). When
// that current brakes (against the frame's rotation w_frame) beyond brake_max, nu_q is moved so
// it equals the limit: nu_q += (b_lim - b_2) 2^s / Bz_qq (the working format's q row, shift s).
// While it clips, x5 (theta_hat - theta*) is held (commit's Ts u3 taken off in advance; exact
// unless x5 saturates): a rotor the limited braking cannot hold leaves the reference angle, and
// x5's feedback would pull the frame after theta* instead of after the rotor.
// Q1.31 pu currents, nu as L nu in Q1.31 V pu, x5 Q7.24 rad. Rounds toward zero in the division;
// saturates. CALLED IN INTERRUPT CONTEXT (cold: only with the bus in the regen band).
[[gnu::noinline, gnu::cold]] std::int32_t brake_clip(const std::int32_t* g, const std::int32_t* zf, RobustState& s,
                                                    std::int32_t nu_d, std::int32_t nu_q, std::int32_t u3,
                                                    std::int32_t w_frame, fx::q31 i_ref, fx::q31 brake_max) {
  std::int32_t z1[5];
  for (int i = 0; i < 5; ++i) z1[i] = predict_row(g, i, zf, s.nu_d, s.nu_q, u3);
  const std::int64_t iq2 = std::int64_t{i_ref} + predict_row(g, 1, z1, nu_d, nu_q, u3);
  const bool fwd = w_frame >= 0;
  const std::int64_t lim = fwd ? -std::int64_t{brake_max} : std::int64_t{brake_max};
  const std::int32_t g_qq = g[bz(1, 1)];
  if ((fwd ? iq2 >= lim : iq2 <= lim) || g_qq <= 0) return nu_q;
  const std::int64_t e = lim - iq2;
  const std::uint64_t mag = (static_cast<std::uint64_t>(e < 0 ? -e : e) << kPredictShift[1]) / static_cast<std::uint32_t>(g_qq);
  const std::int64_t dnu = static_cast<std::int64_t>(mag > 0xFFFFFFFFU ? 0xFFFFFFFFU : mag);
  s.x5 = fx::sub_sat(s.x5, apply(u3, kX5Inc));
  return fx::sat_q31(e < 0 ? std::int64_t{nu_q} - dnu : std::int64_t{nu_q} + dnu);
}

// ---- the feedforward of robust_voltage_ff (control/feedforward.h), with a fast path ----------
// Its products apply(x, c) = sat(round(x m / 2^s)) saturate only for large inputs: with
// |omega*| <= kFfW and |di*/dt| <= kFfDi no term can reach the clamps (|term| <= 2^31 - 2,
// bounds below, exact integer arithmetic), so the saturations of the terms are left out and the
// result is the same value (the final saturations of v_d and of the int64 sum v_q are kept).
// Outside that range, robust_voltage_ff itself.
constexpr FeedforwardCoeffs kFf = kMotorFeedforward;
// Every bound below and of the other fixed-point paths at once (control/motor_limits.h, the check
// hinf_gains runs on a motor file): when it fails, `hinf_gains <design.toml> --motor <motor.toml>
// --board <board.toml>` names the motor constant, the condition and the range that fits.
static_assert(motor_fit(kMotorParams, board::f_pwm_Hz).ok,
              "the motor does not fit the firmware's fixed-point paths: run hinf_gains <design> --motor <file> for the constant and its range");
// largest |x| with |x m| + 2^(s-1) <= (2^31 - 2) 2^s: |round(x m / 2^s)| <= 2^31 - 2
constexpr std::int64_t no_sat_bound(Coef c) {
  const std::int64_t m = c.m < 0 ? -std::int64_t{c.m} : std::int64_t{c.m};
  return ((std::int64_t{2147483646} << c.shift) - (std::int64_t{1} << (c.shift - 1U))) / m;
}
static_assert(kFf.v_per_i.shift >= 30U, "R i terms: |coef| < 1, never saturate (feedforward.h apply)");
static_assert(kFf.v_per_w.shift < 32U && kFf.v_per_wi.shift < 32U && kFf.v_per_di.shift < 32U,
              "bounds computed in int64 (shift < 32)");
// |omega*|: the phi p omega* term, and (|w i / 2^31| <= |w| + 1 for any q31 i) both L p omega* i terms
constexpr std::int64_t kFfWBound =
    no_sat_bound(kFf.v_per_w) < no_sat_bound(kFf.v_per_wi) - 1 ? no_sat_bound(kFf.v_per_w) : no_sat_bound(kFf.v_per_wi) - 1;
constexpr std::int64_t kFfDiBound = no_sat_bound(kFf.v_per_di);
static_assert(kFfWBound > 0 && kFfWBound < 1073741824 && kFfDiBound > 0 && kFfDiBound < 2147483647,
              "fast-path bounds: |w| < 2^30 (w i0, w i below 2^61), 2 * bound < 2^32");
constexpr auto kFfW = static_cast<std::uint32_t>(kFfWBound);
constexpr auto kFfDi = static_cast<std::uint32_t>(kFfDiBound);
// round(x m / 2^s) without the saturation (|result| <= 2^31 - 2 in the fast path). Exact.
template <const Coef& C>
inline std::int32_t apply_in_range(std::int32_t x) {
  return static_cast<std::int32_t>(fx::rshift_round(std::int64_t{x} * C.m, C.shift));
}
constexpr Coef kFfVperI = kFf.v_per_i, kFfVperW = kFf.v_per_w, kFfVperWi = kFf.v_per_wi, kFfVperDi = kFf.v_per_di;

// robust_voltage_ff(r, i_ref, i0, kFf), the same value. Q1.31 of V_base. Rounds to nearest (as
// robust_voltage_ff). Saturates. CALLED IN INTERRUPT CONTEXT.
inline foc::DQ robust_ff(const RefSample& r, CurrentRef i_ref, fx::q31 i0_pu) {
  const std::int32_t w = fx::pin32(r.omega_Q16_radps), di = fx::pin32(i_ref.di_ref_Q16_Aps);
  // |w| <= kFfW <=> w + kFfW in [0, 2 kFfW] (uint32 arithmetic, wraps)
  if (__builtin_expect(static_cast<std::uint32_t>(w) + kFfW > 2U * kFfW ||
                           static_cast<std::uint32_t>(di) + kFfDi > 2U * kFfDi, 0)) {
    return robust_voltage_ff(r, i_ref, i0_pu, kFf);
  }
  const std::int32_t i = fx::pin32(i_ref.i_ref_pu), i0 = fx::pin32(i0_pu);
  // w i / 2^31 rounded: |w i| < 2^30 2^31, no saturation (w_times_i's clamp cannot act)
  const std::int32_t wi = fx::pin32(static_cast<std::int32_t>(fx::rshift_round(std::int64_t{w} * i, 31U)));
  const std::int32_t wi0 = fx::pin32(static_cast<std::int32_t>(fx::rshift_round(std::int64_t{w} * i0, 31U)));
  const fx::q31 vd = fx::sub_sat(apply_in_range<kFfVperI>(i0), apply_in_range<kFfVperWi>(wi));
  const std::int64_t vq = std::int64_t{apply_in_range<kFfVperI>(i)} + apply_in_range<kFfVperW>(w) +
                          apply_in_range<kFfVperWi>(wi0) + apply_in_range<kFfVperDi>(di);
  return foc::DQ{vd, fx::sat_q31(vq)};
}

}  // namespace

// MAIN LOOP ONLY. See robust_law.h.
void robust_work_from_mantissas(const std::int32_t* interp, std::int32_t* work) {
  for (std::uint16_t e = 0; e < kRobustWorkWords; ++e) {
    // |m| < 2^31 and |f.m| < 2^30: the product is exact in int64; the result is <= 2^28 (rows)
    // or <= the I0 range (Q1.31 pu), so it needs no saturation; an entry left out has f = 0.
    // The K entries are stored negated (-K, exact: |value| <= 2^28; see k_init) and by columns
    // (work_pos).
    const auto v = static_cast<std::int32_t>(fx::rshift_round(std::int64_t{interp[e]} * kWork.f[e].m, kWork.f[e].shift));
    work[work_pos(e)] = e >= kk(0, 0) && e <= kk(2, 7) ? -v : v;
  }
}

// MAIN LOOP ONLY (cold: compiled for size). See robust_law.h.
[[gnu::cold]] std::int32_t robust_schedule(std::int32_t omega_Q16_radps, std::int32_t* work) {
  std::int32_t interp[kRobustWorkWords];
  const std::uint32_t res = gain_interp(T::kTable, omega_to_grid<T::kGridShift>(omega_Q16_radps, T::kGridMantissa[0], T::kGridMantissa[T::kGridPoints - 1U]), interp);
  robust_work_from_mantissas(interp, work);
  return grid_to_omega_Q16<T::kGridShift>(res);
}

// CALLED IN INTERRUPT CONTEXT. See robust_law.h for the formats. Rounds to nearest (one rounding
// per output); saturates when storing; the accumulators are bounded by 8 * 2^28 * 2^31 = 2^62.
LawOutput RobustLaw::step(const LawInput& in) {
  const std::int32_t* g = in.gains;
  const fx::angle_q32 theta_now = theta_q32();
  const std::int32_t w_e = fx::sat_q31(std::int64_t{in.ref.omega_Q16_radps} * motor::pole_pairs);
  const fx::q31 i0 = g != nullptr ? g[kI0] : 0;
  v_ff_ = robust_ff(in.ref, in.i_ref, i0);
  if (g == nullptr) {
    u3_ = 0;
    g_ = nullptr;
    w_hat_ = w_e;
    return LawOutput{v_ff_, theta_now, w_e};
  }
  // innovation r = y - C z_p, y = (i_d - I0, i_q - i*): exact in int64, saturated
  const std::int32_t r0 = reg32(std::int64_t{in.i_meas_pu.d} - i0 - s_.a);
  const std::int32_t r1 = reg32(std::int64_t{in.i_meas_pu.q} - in.i_ref.i_ref_pu - s_.b);
  // correct
  std::int32_t zz[5];
  zz[0] = correct<0>(s_.a, g, r0, r1);
  zz[1] = correct<1>(s_.b, g, r0, r1);
  zz[2] = correct<2>(s_.x3, g, r0, r1);
  zz[3] = correct<3>(s_.delta, g, r0, r1);
  zz[4] = correct<4>(s_.d, g, r0, r1);
  // control U = -K [z_f; nu_prev; x5], column by column
  std::int64_t u[3] = {k_init<0>(), k_init<1>(), k_init<2>()};
  k_col<0>(u, g, zz[0]);
  k_col<1>(u, g, zz[1]);
  k_col<2>(u, g, zz[2]);
  k_col<3>(u, g, zz[3]);
  k_col<4>(u, g, zz[4]);
  k_col<5>(u, g, s_.nu_d);
  k_col<6>(u, g, s_.nu_q);
  k_col<7>(u, g, s_.x5);
  const std::int32_t nu_d = reg32(out_round<10>(u[0]));
  std::int32_t nu_q = reg32(out_round<11>(u[1]));
  const std::int32_t u3 = reg32(out_round<12>(u[2]));
  w_hat_ = fx::add_sat(w_e, u3);
  // the regenerative limit on the q current the command makes (below the band: one compare)
  if (__builtin_expect(in.i_brake_max_pu != fx::kQ31Max, 0))
    nu_q = brake_clip(g, zz, s_, nu_d, nu_q, u3, w_hat_, in.i_ref.i_ref_pu, in.i_brake_max_pu);
  // voltage request v = v_ff + L nu (nu stored as L nu in V pu)
  const foc::DQ v{fx::add_sat(v_ff_.d, nu_d), fx::add_sat(v_ff_.q, nu_q)};
  for (int i = 0; i < 5; ++i) zf_[i] = zz[i];
  u3_ = u3;
  g_ = g;
  return LawOutput{v, theta_now, w_hat_};
}

// CALLED IN INTERRUPT CONTEXT, after the compare values are written (the state update is off the
// ADC -> compare path). Predicts with the voltage applied during this period (nu_prev, still the
// stored one) and this period's u3, advances x5 and theta_hat, then stores the APPLIED voltage as
// the next nu_prev. Q1.31 V pu; exact differences, saturates.
void RobustLaw::commit(foc::DQ v_applied_pu, bool /*limited*/) {
  // (the new nu_prev first, from the arguments; the prediction uses the one applied during this
  // period, kept in nd, nq)
  const std::int32_t nd = s_.nu_d, nq = s_.nu_q;
  s_.nu_d = fx::sub_sat(v_applied_pu.d, v_ff_.d);
  s_.nu_q = fx::sub_sat(v_applied_pu.q, v_ff_.q);
  // theta_hat += Ts (p omega* + u3)
  s_.theta += static_cast<std::uint64_t>(std::int64_t{w_hat_} * kThetaInc);
  if (g_ != nullptr) {
    const std::int32_t* g = g_;
    s_.a = predict<0>(g, zf_, nd, nq, u3_);
    s_.b = predict<1>(g, zf_, nd, nq, u3_);
    s_.x3 = predict<2>(g, zf_, nd, nq, u3_);
    s_.delta = predict<3>(g, zf_, nd, nq, u3_);
    s_.d = predict<4>(g, zf_, nd, nq, u3_);
    // x5 += Ts u3 (Q24 rad)
    s_.x5 = fx::add_sat(s_.x5, apply(u3_, kX5Inc));
  }
}

}  // namespace hinf::ctl
