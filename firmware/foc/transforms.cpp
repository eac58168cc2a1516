// FOC transforms in Q1.31 (svpwm, limit_voltage; Clarke and Park are inline in transforms.h).
// Every routine: products exact in int64 (SMULL/SMLAL), one rounding to nearest (ties toward
// +inf, fixed/q.h), saturation to the symmetric range when storing. All are CALLED IN INTERRUPT
// CONTEXT (PWM ISR): no division, no loop except the square root on the limiting path of
// limit_voltage.
#include "foc/transforms.h"

namespace hinf::foc {
namespace {

using fx::kQ31Max;
using fx::kQ31Min;

using detail::kInvSqrt3Q31;
using detail::kThirdQ31;
using detail::kTwoThirdsQ31;

// Constants quantised at compile time (round to nearest). Their quantisation errors, in units
// of the constant's LSB, are what the tests' LSB bounds add to the 0.5 LSB of the final rounding.
// (kInvSqrt3Q31, kTwoThirdsQ31, kThirdQ31: transforms.h, for the inline Clarke transforms.)
constexpr std::int32_t kSqrt3Half = fx::q31_from_double(0.86602540378443864676);  // sqrt(3)/2: 1859775393 (-0.38)
static_assert(kInvSqrt3Q31 == 1239850262 && kTwoThirdsQ31 == 1431655765 && kThirdQ31 == 715827883 &&
                  kSqrt3Half == 1859775393,
              "constants must be the nearest Q1.31 values (the tests' error bounds assume it)");
// Clarke3 alpha = a*(2/3) - (b + c)*(1/3): with these two roundings a + b + c = 0 gives
// a*(K23 + K13) = a * 2^31 exactly, so clarke3 equals clarke2 bit for bit on balanced currents.
static_assert(std::int64_t{kTwoThirdsQ31} + kThirdQ31 == (std::int64_t{1} << 31), "2/3 + 1/3 = 1 exactly");

// 2^61: 1.0 in the phase-voltage scale (units 2^-61), 0.5 in the duty scale (units 2^-62).
constexpr std::int64_t kTwoTo61 = std::int64_t{1} << 61;
constexpr std::int32_t kOneQ30 = std::int32_t{1} << 30;  // duty 1.0 in Q2.30

// One SVPWM leg from w = W + 2^31, W = 2^61 + 2 v - (max + min) the duty in units of 2^-62
// (|W| < 1.7 * 2^62): duty rounded to Q2.30 as the high word of w (fits int32), clipped to
// [0, 1], then compare = round(duty * period) <= period (product < 2^46) as the high word of
// duty * 4 period + 2^31 (4 period < 2^18: one SMLAL).
inline std::uint16_t leg_compare(std::int64_t w, std::int32_t period_x4) {
  std::int32_t duty_q30 = static_cast<std::int32_t>(w >> 32);
  duty_q30 = duty_q30 < 0 ? 0 : (duty_q30 > kOneQ30 ? kOneQ30 : duty_q30);
  const std::int64_t ticks = std::int64_t{duty_q30} * period_x4 + (std::int64_t{1} << 31U);
  return static_cast<std::uint16_t>(ticks >> 32U);
}
}  // namespace





// Phase voltages in int64 units of 2^-61, exact but for sqrt(3)/2 in Q1.31 (-0.38 LSB) and a
// 2^-62 floor; no int64 overflow for any input (INT32_MIN included). Clipped iff max - min > 1,
// exactly in this arithmetic. Duty rounded to Q2.30, compare = round(duty * period), ties up
// (zero vector -> (period + 1) / 2). Saturates (clips to [0, period]) and reports it.
// CALLED IN INTERRUPT CONTEXT.
SvpwmOut svpwm(AlphaBeta v_ab, std::uint16_t period_ticks) {
  // Phase voltages (units 2^-61): h = alpha/2, t = floor(beta sqrt(3)/2 in 2^-62) / 2, v_a = 2h,
  // v_b = t - h, v_c = -t - h (sum 0 exactly). No sort: max(v_b, v_c) = |t| - h, min = -|t| - h,
  // and v_a = 2h is above both iff 3h > |t|, below both iff 3h < -|t|; so the median is |t| - h,
  // -|t| - h or 2h, i.e. median - 2h = clamp(3h, -|t|, |t|) - 3h, and the spread max - min =
  // |t| + max(|t|, |3h|). With x = 2^61 + 2^31 + median - 2h (|x| < 2.5 * 2^61) the legs' duties
  // W + 2^31 = 2^61 + 2 v + median + 2^31 are x + 6h, x + 2t, x - 2t.
  const std::int64_t t = (std::int64_t{v_ab.beta} * kSqrt3Half) >> 1;
  const std::int64_t h3 = std::int64_t{v_ab.alpha} * (std::int64_t{3} << 29);  // 3h, |3h| <= 1.5 * 2^61
  const std::int64_t t_abs = t < 0 ? -t : t;
  const std::int64_t h3_clamped = h3 > t_abs ? t_abs : (h3 < -t_abs ? -t_abs : h3);
  const std::int64_t x = kTwoTo61 + (std::int64_t{1} << 31) + (h3_clamped - h3);
  const std::int64_t h3_abs = h3 < 0 ? -h3 : h3;
  const std::int64_t spread = t_abs + (h3_abs > t_abs ? h3_abs : t_abs);
  const std::int32_t p4 = std::int32_t{period_ticks} * 4;
  const Compare3 cmp{leg_compare((x + h3) + h3, p4), leg_compare(x + 2 * t, p4), leg_compare(x - 2 * t, p4)};
  return SvpwmOut{cmp, spread > kTwoTo61};  // clipped iff spread > 1
}

// Exact integer circle test d^2 + q^2 > v_max^2 (uint64, < 2^63 + 2^62); limited d = clamp,
// q = sign(q) floor(sqrt(v_max^2 - d^2)): never outside the circle, at most 1 LSB inside it.
// Q1.31, rounds down, never overflows. v_max <= 0 -> zero vector. CALLED IN INTERRUPT CONTEXT.
VoltageLimitOut limit_voltage(DQ v, q31 v_max) {
  if (v_max <= 0) return VoltageLimitOut{DQ{0, 0}, (v.d | v.q) != 0};
  const auto d2 = static_cast<std::uint64_t>(std::int64_t{v.d} * v.d);
  const auto q2 = static_cast<std::uint64_t>(std::int64_t{v.q} * v.q);
  const auto m2 = static_cast<std::uint64_t>(std::int64_t{v_max} * v_max);
  if (d2 + q2 <= m2) return VoltageLimitOut{v, false};  // the common case: no square root
  if (d2 >= m2) return VoltageLimitOut{DQ{v.d < 0 ? -v_max : v_max, 0}, true};
  const auto q_lim = static_cast<q31>(fx::isqrt64(m2 - d2));  // < v_max; here |q| > q_lim
  return VoltageLimitOut{DQ{v.d, v.q < 0 ? -q_lim : q_lim}, true};
}

}  // namespace hinf::foc
