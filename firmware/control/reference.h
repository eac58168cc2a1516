// Speed reference generator: a table of segments evaluated in closed form once per PWM period.
//
// Why: Theorem 2 of the paper needs omega* twice continuously differentiable with bounded
// derivatives, and the feedforward (21) needs d(omega*)/dt and d^2(omega*)/dt^2 (for di*/dt).
// The paper's profile (31) is piecewise linear; here every corner is replaced by a C^2 blend:
// over a blend of Nb periods (duration T_b = Nb * Ts) CENTRED on the corner, the acceleration
// follows a smoothstep from the old slope a0 to the new slope a1:
//     s = k / Nb in [0, 1),  a(s) = a0 + (a1 - a0) (3 s^2 - 2 s^3)
//     omega(s) = omega0 + a0 T_b s + (a1 - a0) T_b (s^3 - s^4 / 2)
//     jerk(s)  = (a1 - a0) / T_b * 6 s (1 - s)          (0 at both ends: omega'' continuous)
// Peak jerk 1.5 |a1 - a0| / T_b. A centred blend leaves the profile on the original line after
// the blend (the smoothstep integrates to one half), so the blended profile differs from (31)
// only within T_b / 2 of a corner, by at most |a1 - a0| T_b / 16 (at the corner).
// The same segments describe a user speed command with acceleration and jerk limits, planned at
// run time in the main loop (plan_speed_command).
//
// Formats (units in the names, all integer; no floating point at run time):
//   time        uint32 PWM periods n since the drive started (the ISR's period counter).
//   omega       int32 Q15.16 rad/s, MECHANICAL (raw * 2^-16 rad/s; +-32768 rad/s).
//   domega      int32 Q19.12 rad/s^2 (raw * 2^-12; +-524288 rad/s^2).
//   d2omega     int32 Q23.8 rad/s^3 (raw * 2^-8; +-8.4e6 rad/s^3).
//   inc         int32, a0 * Ts in 2^-32 rad/s per period (slope of a segment, high resolution so a
//               long ramp does not drift: the error is <= 2^-33 rad/s per period of the segment).
//   profiles are defined in rad/s; the paper's (31) is built for an explicit unit (SpeedUnit).
// Evaluation (ref_eval) is closed form per period from the segment start: no accumulation, no
// division, a handful of 32x32->64 multiplies. CALLED IN INTERRUPT CONTEXT.
#pragma once

#include <cstddef>
#include <cstdint>

namespace hinf::ctl {

inline constexpr unsigned kOmegaFracBits = 16U;    // omega_Q16_radps
inline constexpr unsigned kDomegaFracBits = 12U;   // domega_Q12_radps2
inline constexpr unsigned kD2omegaFracBits = 8U;   // d2omega_Q8_radps3

struct RefSample {
  std::int32_t omega_Q16_radps;     // omega*, Q15.16 rad/s (mechanical)
  std::int32_t domega_Q12_radps2;   // d omega*/dt, Q19.12 rad/s^2
  std::int32_t d2omega_Q8_radps3;   // d^2 omega*/dt^2, Q23.8 rad/s^3
};

// One segment. A "linear" segment has len_periods == 0 (constant acceleration a0 until the next
// segment); a blend has len_periods = Nb > 0 and the next segment starts exactly Nb periods later.
struct RefSegment {
  std::uint32_t n_start;           // first period of the segment
  std::uint32_t len_periods;       // blend length Nb (0: linear segment)
  std::int32_t omega0_Q16_radps;   // omega at n_start
  std::int32_t a0_Q12_radps2;      // acceleration at n_start
  std::int32_t inc_Q32_radps;      // a0 * Ts in 2^-32 rad/s per period
  std::int32_t da_Q12_radps2;      // a1 - a0 over the blend (0 for linear)
  std::int32_t b_Q16_radps;        // (a1 - a0) * T_b in Q16 rad/s (0 for linear)
  std::int32_t jc6_Q8_radps3;      // 6 (a1 - a0) / T_b in Q8 rad/s^3 (0 for linear)
  std::uint64_t s_step_q52;        // round(2^52 / Nb): s = k * s_step / 2^21 in Q1.31 (0 for linear)
};

struct RefProfile {
  const RefSegment* seg;
  std::uint16_t count;   // >= 1; seg[0].n_start == 0; the last segment is linear with a0 == 0
};

// Evaluation cursor: index of the segment used last (the ISR's O(1) lookup).
struct RefCursor {
  std::uint16_t index = 0U;
};

// Samples the profile at period n. The cursor moves forward while the next segment has started
// (O(1) per period when n increases by one); if n is before the cursor's segment it restarts at 0.
// Q formats as above. Rounds to nearest (each product once). Saturates to int32.
// CALLED IN INTERRUPT CONTEXT (no division, no loop except the cursor advance).
RefSample ref_eval(const RefProfile& profile, std::uint32_t n, RefCursor& cursor);

// Scales a sample by scale_Q24 (Q8.24, 1.0 = 2^24): every field * scale, rounds to nearest,
// saturates. Exact for scale 1.0. CALLED IN INTERRUPT CONTEXT.
RefSample ref_scale(RefSample r, std::int32_t scale_Q24);

// ---- segment construction (shared by the compile-time builder and the run-time planner) ----

// Builds a segment from integer quantities; inc is given separately (the builders compute it at
// the best precision they have). f_pwm_periods_per_s: PWM frequency as an integer (20000).
// Divisions are fine here (compile time or main loop). Rounds to nearest; saturates.
constexpr std::int64_t div_round(std::int64_t num, std::int64_t den) {
  // round(num / den) to nearest, ties away from zero; den > 0.
  return num >= 0 ? (num + den / 2) / den : -((-num + den / 2) / den);
}
constexpr std::int32_t sat_i32(std::int64_t v) {
  return v > 2147483647 ? 2147483647 : (v < -2147483647 ? -2147483647 : static_cast<std::int32_t>(v));
}
constexpr RefSegment make_segment(std::uint32_t n_start, std::uint32_t len_periods, std::int32_t omega0_Q16,
                                  std::int32_t a0_Q12, std::int32_t inc_Q32, std::int32_t da_Q12,
                                  std::uint32_t f_pwm_periods_per_s) {
  RefSegment s{};
  s.n_start = n_start;
  s.len_periods = len_periods;
  s.omega0_Q16_radps = omega0_Q16;
  s.a0_Q12_radps2 = a0_Q12;
  s.inc_Q32_radps = inc_Q32;
  if (len_periods > 0U) {
    const std::int64_t f = f_pwm_periods_per_s;
    const std::int64_t nb = len_periods;
    s.da_Q12_radps2 = da_Q12;
    // B = da * Nb / f  (Q12 -> Q16: * 16)
    s.b_Q16_radps = sat_i32(div_round(std::int64_t{da_Q12} * nb * 16, f));
    // jc6 = 6 da f / Nb  (Q12 -> Q8: / 16)
    s.jc6_Q8_radps3 = sat_i32(div_round(std::int64_t{da_Q12} * 6 * f, nb * 16));
    s.s_step_q52 = static_cast<std::uint64_t>(div_round(std::int64_t{1} << 52, nb));
  }
  return s;
}

// ---- the paper's profile (31), built at compile time ----------------------------------------

// The unit in which the profile's numbers are read: the paper does not state it, so both readings
// are offered (command `ref paper31 rpm|rad_s`).
enum class SpeedUnit : std::uint8_t { rpm = 0U, rad_s = 1U };

constexpr double unit_to_radps(SpeedUnit u) {
  return u == SpeedUnit::rpm ? 6.283185307179586476925286766559 / 60.0 : 1.0;
}

// A knot of a piecewise-linear profile: value (in the profile's unit) at time t_s. Between knots
// the profile is linear; before the first knot and after the last it holds the value.
struct Knot {
  double t_s;
  double value;
};

// A built profile with storage. ok == false when the knots cannot be blended (a blend would start
// before t = 0, overlap the next one, or a value/slope leaves the formats): the caller
// static_asserts ok.
template <std::size_t N>
struct RefTable {
  RefSegment seg[N];
  std::uint16_t count;
  bool ok;
  constexpr RefProfile profile() const { return RefProfile{seg, count}; }
};

// Double-precision helpers for the builder (compile time only).
constexpr std::int64_t round_d(double x) {
  return x >= 0.0 ? static_cast<std::int64_t>(x + 0.5) : -static_cast<std::int64_t>(-x + 0.5);
}
constexpr double pow2(int e) {
  double r = 1.0;
  for (int i = 0; i < e; ++i) r *= 2.0;
  return r;
}
constexpr bool fits_i32(double x) { return x < 2147483647.0 && x > -2147483647.0; }

// Blends every corner of a piecewise-linear profile (knots, in `unit`) with a C^2 smoothstep blend
// of blend_periods (even) PWM periods centred on the corner (corner times rounded to periods).
// COMPILE TIME (constexpr; uses double). At most 2K + 1 segments.
template <std::size_t K>
constexpr RefTable<2 * K + 1> build_piecewise_linear(const Knot (&knots)[K], SpeedUnit unit,
                                                     std::uint32_t f_pwm_periods_per_s,
                                                     std::uint32_t blend_periods) {
  RefTable<2 * K + 1> t{};
  t.ok = blend_periods >= 2U && (blend_periods % 2U) == 0U && K >= 1U;
  const double u = unit_to_radps(unit);
  const double f = static_cast<double>(f_pwm_periods_per_s);
  const double ts = 1.0 / f;
  const double tb = static_cast<double>(blend_periods) * ts;
  const std::uint32_t half = blend_periods / 2U;
  // Corner periods and slopes (rad/s^2) before/after each knot.
  double w = knots[0].value * u;   // exact speed (double) at the current segment start
  double a = 0.0;                  // slope of the current segment (rad/s^2)
  std::uint32_t n = 0U;            // current segment start (periods)
  std::uint16_t c = 0U;
  auto push = [&](std::uint32_t n_start, std::uint32_t len, double w0, double a0, double da) {
    const double w0q = w0 * pow2(16), a0q = a0 * pow2(12), daq = da * pow2(12), incq = a0 * ts * pow2(32);
    if (!fits_i32(w0q) || !fits_i32(a0q) || !fits_i32(daq) || !fits_i32(incq) ||
        !fits_i32(6.0 * da / tb * pow2(8)) || !fits_i32(da * tb * pow2(16))) {
      t.ok = false;
      return;
    }
    t.seg[c] = make_segment(n_start, len, static_cast<std::int32_t>(round_d(w0q)), static_cast<std::int32_t>(round_d(a0q)),
                            static_cast<std::int32_t>(round_d(incq)), static_cast<std::int32_t>(round_d(daq)),
                            f_pwm_periods_per_s);
    if (len > 0U) {  // blend coefficients from the exact slope change (not the rounded Q12 one)
      t.seg[c].b_Q16_radps = static_cast<std::int32_t>(round_d(da * tb * pow2(16)));
      t.seg[c].jc6_Q8_radps3 = static_cast<std::int32_t>(round_d(6.0 * da / tb * pow2(8)));
    }
    ++c;
  };
  for (std::size_t i = 0; i < K; ++i) {
    const double a_next =
        (i + 1 < K) ? (knots[i + 1].value - knots[i].value) * u / (knots[i + 1].t_s - knots[i].t_s) : 0.0;
    if (i + 1 < K && !(knots[i + 1].t_s > knots[i].t_s)) t.ok = false;
    const double da = a_next - a;
    if (da == 0.0) continue;  // no corner here
    const std::int64_t nc = round_d(knots[i].t_s * f);
    if (nc < static_cast<std::int64_t>(half) || nc - half < static_cast<std::int64_t>(n)) {
      t.ok = false;  // blend would start before t = 0 or before the previous blend ended
      break;
    }
    const std::uint32_t nb0 = static_cast<std::uint32_t>(nc) - half;
    // linear segment up to the blend (skipped when it has zero length)
    if (nb0 > n || c == 0U) {
      push(n, 0U, w, a, 0.0);
      w += a * static_cast<double>(nb0 - n) * ts;
    }
    push(nb0, blend_periods, w, a, da);
    w += a * tb + da * tb / 2.0;
    a = a_next;
    n = nb0 + blend_periods;
  }
  push(n, 0U, w, a, 0.0);  // final hold (a == 0 after the last knot)
  if (a != 0.0) t.ok = false;
  t.count = c;
  return t;
}

// The paper's reference (31) as (time s, speed) knots, the speed in the profile's unit (SpeedUnit).
inline constexpr Knot kPaper31Knots[] = {
    {0.0, 0.0},    {0.5, 0.0},    {1.5, 750.0}, {3.5, 750.0}, {4.5, 1500.0},
    {6.5, 1500.0}, {7.5, -750.0}, {9.0, -750.0}, {9.5, 0.0},
};
// Blend duration of the shipped paper profile: 20 ms (400 periods at 20 kHz). Peak jerk
// 1.5 * 2250 rpm/s / 20 ms = 1.77e4 rad/s^3 (rpm reading); max deviation from (31) 2250 rpm/s *
// 20 ms / 16 = 2.8 rpm at the sharpest corner.
inline constexpr double kPaper31BlendSeconds = 0.020;

template <std::uint32_t FPwm>
constexpr RefTable<2 * (sizeof kPaper31Knots / sizeof kPaper31Knots[0]) + 1> build_paper31(SpeedUnit unit) {
  constexpr auto nb = static_cast<std::uint32_t>(kPaper31BlendSeconds * FPwm + 0.5) & ~1U;
  return build_piecewise_linear(kPaper31Knots, unit, FPwm, nb);
}

// ---- run-time speed command with acceleration and jerk limits (MAIN LOOP) --------------------

inline constexpr std::uint16_t kPlanMaxSegments = 6U;

struct RefPlan {
  RefSegment seg[kPlanMaxSegments];
  std::uint16_t count;
  constexpr RefProfile profile() const { return RefProfile{seg, count}; }
};

struct RefLimits {
  std::int32_t a_max_Q12_radps2;   // > 0
  std::int32_t j_max_Q8_radps3;    // > 0
};

enum class PlanStatus : std::uint8_t { kOk = 0U, kBadLimits = 1U, kOutOfRange = 2U };

// Plans a move from `start` (the current profile's sample at period n_start: omega and domega;
// its jerk is not carried over) to the constant speed target_Q16_radps. Shape: if domega != 0, a
// blend to zero acceleration (jerk-limited); then a blend up to the peak acceleration, a constant-
// acceleration segment (if a_max is reached), a blend down to zero arriving at the target, and a
// hold. Blend durations are rounded UP to whole periods and the peak acceleration is recomputed
// from the rounded durations, so |domega| <= a_max and |d2omega| <= j_max hold exactly (up to
// the LSB of each format). Every segment starts at the exact integer value the previous one
// reaches (continuous by construction); the final speed equals the target to within
// |target| * 2^-31 + 1 LSB (the slope's resolution). Integer math with divisions and one integer
// square root. MAIN LOOP ONLY (not interrupt context).
PlanStatus plan_speed_command(RefSample start, std::uint32_t n_start, std::int32_t target_Q16_radps,
                              RefLimits limits, std::uint32_t f_pwm_periods_per_s, RefPlan& out);

}  // namespace hinf::ctl
