// Dead-time compensation in the modulator (issue 5, part 4; design.md: "dead-time compensation
// is mandatory").
//
// Why: during the dead time Td both switches of a leg are off and the phase follows the diode
// that conducts, i.e. the sign of the phase current. With the centre-aligned counter (period
// 2 ARR ticks, duty = compare / ARR, high side on while the counter is below compare), a leg with
// i > 0 (into the motor) loses Td of high-side time per period (its turn-on edge is delayed,
// the low diode holds the phase at 0 V); with i < 0 it gains Td (the high diode conducts while
// the low side's turn-on is delayed). In compare units that is Td / 2 ticks. Compensation:
//     compare_x += round(ramp(i_x) * Td / 2),   ramp(i) = clamp(i / i_band, -1, 1)
// where the linear ramp over the current-sign deadband |i| < i_band keeps the correction from
// chattering at the zero crossing (the diode state there is not known from a noisy sample).
//
// Formats: compare values in timer ticks (uint16, 0..period); currents Q1.31 per unit of the app's
// current base; ramp Q1.31 (i * (1 / i_band) with a compile-time mantissa and shift, saturated
// to +-(1 - 2^-31)). Rounding: to nearest (ties up), |error| <= 0.5 tick + Td * 2^-32.
// Overflow: the ramp saturates; each compare value is clamped to [0, period_ticks].
// Stateless. CALLED IN INTERRUPT CONTEXT.
#pragma once

#include <cstdint>

#include "fixed/q.h"
#include "foc/transforms.h"

namespace hinf::foc {

struct DeadtimeComp {
  std::uint16_t td_ticks;   // dead time in timer ticks (the board's dead_time_ticks)
  std::int32_t ramp_m;      // 1 / i_band as ramp_m * 2^-ramp_shift (pu^-1)
  std::uint8_t ramp_shift;  // 1..62
  bool ok;                  // false: i_band out of range (the caller static_asserts ok)
  // The ramp saturates exactly for i >= i_sat_hi (to +max) and i <= i_sat_lo (to -max): with
  // ramp_m > 0, floor((i m + 2^(s-1)) / 2^s) is monotone in i (thresholds exact, integers).
  std::int32_t i_sat_hi = 0, i_sat_lo = 0;
};

// Builds the coefficients from the dead time and the deadband half-width i_band (pu, > 0; e.g.
// 20 mA / I_base). COMPILE TIME ONLY (uses double).
constexpr DeadtimeComp make_deadtime_comp(std::uint16_t td_ticks, double i_band_pu) {
  DeadtimeComp c{td_ticks, 0, 1U, false};
  if (!(i_band_pu > 0.0) || i_band_pu > 1.0) return c;
  const double k = 1.0 / i_band_pu;  // >= 1
  int shift = 0;
  double m = k;
  while (m < 536870912.0 && shift < 62) {  // |m| in [2^29, 2^30)
    m *= 2.0;
    ++shift;
  }
  if (shift < 1 || m >= 1073741824.0) return c;
  c.ramp_m = static_cast<std::int32_t>(m + 0.5);
  c.ramp_shift = static_cast<std::uint8_t>(shift);
  c.ok = true;
  // +max iff i m + h >= M 2^s; -max iff i m + h < (1 - M) 2^s (M = 2^31 - 1, h = 2^(s-1)); the
  // int64 arithmetic needs shift <= 31 (2^31 2^31 + ... < 2^63)
  if (shift > 31) return DeadtimeComp{td_ticks, 0, 1U, false};
  const std::int64_t h = std::int64_t{1} << (shift - 1);
  const std::int64_t mm = c.ramp_m;
  const std::int64_t p = std::int64_t{2147483647} * (std::int64_t{1} << shift) - h;        // > 0
  const std::int64_t n = std::int64_t{-2147483646} * (std::int64_t{1} << shift) - h;       // < 0
  const std::int64_t hi = (p + mm - 1) / mm;  // ceil(p / m)
  const std::int64_t lo = n / mm - 1;         // i m < n <=> i < n / m <=> i <= ceil(n / m) - 1 (/ truncates)
  // (1 / i_band >= 1: both lie within int32; checked)
  if (hi > 2147483647 || lo < -2147483647 - 1) return DeadtimeComp{td_ticks, 0, 1U, false};
  c.i_sat_hi = static_cast<std::int32_t>(hi);
  c.i_sat_lo = static_cast<std::int32_t>(lo);
  return c;
}

// Inline (header): with the app's constexpr coefficients the shift and the multipliers are
// compile-time constants in the ISR (a run-time shift costs a 64-bit shift sequence per leg).

// The correction of one leg in ticks (signed): round(ramp(i) * Td / 2). ramp Q1.31 (saturated);
// ramp * td / 2 = ramp * td / 2^32 rounded. CALLED IN INTERRUPT CONTEXT.
inline std::int32_t deadtime_ticks(q31 i, const DeadtimeComp& k) {
  // (the saturated ramp, the common case beyond the band, found by two 32-bit compares against
  // the exact thresholds instead of two 64-bit compares after the product; the same value)
  q31 ramp = fx::kQ31Max;
  if (i <= k.i_sat_lo) {
    ramp = fx::kQ31Min;
  } else if (i < k.i_sat_hi) {
    // |.| < 2^31 - 1 (pin32: a 32-bit value for the product below)
    ramp = fx::pin32(static_cast<q31>(fx::rshift_round(std::int64_t{i} * k.ramp_m, k.ramp_shift)));
  }
  return static_cast<std::int32_t>(fx::rshift_round(std::int64_t{ramp} * k.td_ticks, 32U));
}

namespace detail {
// compare + delta clamped to [0, period]. CALLED IN INTERRUPT CONTEXT.
inline std::uint16_t add_clamp(std::uint16_t c, std::int32_t delta, std::uint16_t period) {
  const std::int32_t v = std::int32_t{c} + delta;
  return static_cast<std::uint16_t>(v < 0 ? 0 : (v > period ? period : v));
}
}  // namespace detail

// Adds the compensation to each leg's compare value (see top). i_a, i_b, i_c: phase currents of
// this period's sample, Q1.31 pu. CALLED IN INTERRUPT CONTEXT.
inline Compare3 deadtime_compensate(Compare3 c, q31 i_a, q31 i_b, q31 i_c, const DeadtimeComp& k, std::uint16_t period_ticks) {
  return Compare3{detail::add_clamp(c.a, deadtime_ticks(i_a, k), period_ticks),
                  detail::add_clamp(c.b, deadtime_ticks(i_b, k), period_ticks),
                  detail::add_clamp(c.c, deadtime_ticks(i_c, k), period_ticks)};
}

}  // namespace hinf::foc
