// Dead-time compensation in the modulator (what was measured and tried: firmware/README.md,
// "Design notes").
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
// Formats: compare values in timer ticks (uint16, 0..period); currents Q1.31 per unit of the
// firmware's current base (units/per_unit.h); the correction is one multiply: ticks = round(i * M / 2^S) with the compile-time
// mantissa M = Td / (2 i_band) 2^(S - 31) (ticks per pu), clamped to +-(Td / 2) (integer half,
// floor). Rounding: to nearest (ties up), |error| <= 0.5 tick + M's 2^-30 relative error.
// Overflow: |i * M| < 2^62 in int64; the clamp bounds the result; each compare value is clamped to
// [0, period_ticks]. Stateless. CALLED IN INTERRUPT CONTEXT.
#pragma once

#include <cstdint>

#include "fixed/q.h"
#include "foc/transforms.h"

namespace hinf::foc {

struct DeadtimeComp {
  std::uint16_t td_ticks;   // dead time in timer ticks (the board's dead_time_ticks)
  std::int32_t m;           // ticks per pu of current inside the band, as m * 2^-(shift - 31)
  std::uint8_t shift;       // 32..62
  std::int32_t half_ticks;  // the full correction td_ticks / 2 (floor)
  bool ok;                  // false: i_band or the dead time out of range (the caller static_asserts ok)
};

// Builds the coefficients from the dead time and the deadband half-width i_band (pu, > 0; e.g.
// 12.5 mA / I_base). COMPILE TIME ONLY (uses double).
constexpr DeadtimeComp make_deadtime_comp(std::uint16_t td_ticks, double i_band_pu) {
  DeadtimeComp c{td_ticks, 0, 32U, static_cast<std::int32_t>(td_ticks / 2U), false};
  if (!(i_band_pu > 0.0) || i_band_pu > 1.0 || td_ticks == 0U) return c;
  const double k = static_cast<double>(td_ticks) / 2.0 / i_band_pu;  // ticks per pu
  int shift = 31;
  double m = k;
  while (m < 1073741824.0 && shift < 62) {  // |m| in [2^30, 2^31)
    m *= 2.0;
    ++shift;
  }
  if (shift < 32 || m >= 2147483648.0) return c;
  c.m = static_cast<std::int32_t>(m + 0.5 < 2147483647.0 ? m + 0.5 : 2147483647.0);
  c.shift = static_cast<std::uint8_t>(shift);
  c.ok = true;
  return c;
}

// Inline (header): with the drive's constexpr coefficients (drive/modulator.h) the shift and the
// multiplier are compile-time constants in the ISR.

// The correction of one leg in ticks (signed): clamp(round(i Td / (2 i_band)), +-Td/2), the
// current i in Q(31 - extra_shift) (extra_shift 0: Q1.31 pu; 1: Q2.30). One SMULL, rounding add,
// shift, clamp. CALLED IN INTERRUPT CONTEXT.
inline std::int32_t deadtime_ticks(std::int32_t i, const DeadtimeComp& k, unsigned extra_shift = 0U) {
  const std::int64_t t = fx::rshift_round(std::int64_t{i} * k.m, k.shift - extra_shift);
  return t > k.half_ticks ? k.half_ticks : (t < -k.half_ticks ? -k.half_ticks : static_cast<std::int32_t>(t));
}

namespace detail {
// compare + delta clamped to [0, period]. CALLED IN INTERRUPT CONTEXT.
inline std::uint16_t add_clamp(std::uint16_t c, std::int32_t delta, std::uint16_t period) {
  const std::int32_t v = std::int32_t{c} + delta;
  return static_cast<std::uint16_t>(v < 0 ? 0 : (v > period ? period : v));
}
// sqrt(3)/2 in Q1.31 (1859775393).
inline constexpr std::int32_t kHalfSqrt3Q31 = 1859775393;
}  // namespace detail

// Adds the compensation to each leg's compare value (see top) for the current i_dq (Q1.31 pu) in
// the frame at sin/cos sc: its phase currents a = alpha, b, c = -alpha/2 +- (sqrt3/2) beta are
// formed at half scale (Q2.30, truncated: 2^-30 pu steps, far below any ramp width; |i| <= 1 pu
// keeps every product and phase in int32) with no saturation, which the ramp's clamp makes
// unnecessary. CALLED IN INTERRUPT CONTEXT.
inline Compare3 deadtime_compensate(Compare3 c, DQ i_dq, fx::SinCos sc, const DeadtimeComp& k, std::uint16_t period_ticks) {
  // (the int64 products fit; >> 32 of a signed value: arithmetic on every target (GCC, Clang))
  // (fx::pin32: each operand multiplied as an int32, SMULL/SMLAL, wherever the caller computed it)
  const auto hi = [](std::int64_t v) { return static_cast<std::int32_t>(v >> 32U); };
  const std::int32_t id = fx::pin32(i_dq.d), iq = fx::pin32(i_dq.q), sn = fx::pin32(sc.sin), cs = fx::pin32(sc.cos);
  const std::int32_t alpha = hi(std::int64_t{id} * cs - std::int64_t{iq} * sn);  // Q2.30
  const std::int32_t beta = hi(std::int64_t{id} * sn + std::int64_t{iq} * cs);
  const std::int32_t hb = hi(std::int64_t{beta} * detail::kHalfSqrt3Q31 * 2);                    // (sqrt3/2) beta, Q2.30
  const std::int32_t half_alpha = alpha / 2;
  return Compare3{detail::add_clamp(c.a, deadtime_ticks(alpha, k, 1U), period_ticks),
                  detail::add_clamp(c.b, deadtime_ticks(hb - half_alpha, k, 1U), period_ticks),
                  detail::add_clamp(c.c, deadtime_ticks(-hb - half_alpha, k, 1U), period_ticks)};
}

// Input dead-zone compensation (the emulator's [inverter] dead_zone_V; what it gains:
// firmware/README.md, "Design notes"): an inverter that drops dz of each phase
// voltage's differential part is inverted by adding dz sgn(x_k) to each leg, x_k = c_k - mean(c)
// of the modulator's compare values (their common mode does not reach a star-connected motor).
// The sign is a ramp as wide as the dead zone: the correction is clamp(x_k, -dz, +dz), so a
// phase voltage near zero (where noise flips the sign) gets at most its own size added.
// dz_ticks in 0 .. 2^13 (dz / v_bus * period; the caller clamps). Integer arithmetic: 3 x_k =
// 3 c_k - sum exactly (|.| <= 2 period), clamped to +-3 dz, divided by 3 (toward zero); each leg
// clamped to [0, period]. CALLED IN INTERRUPT CONTEXT.
inline Compare3 deadzone_compensate(Compare3 sign_from, Compare3 c, std::int32_t dz_ticks, std::uint16_t period_ticks) {
  const std::int32_t sum = std::int32_t{sign_from.a} + sign_from.b + sign_from.c;
  const std::int32_t lim = 3 * dz_ticks;
  const auto leg = [&](std::uint16_t s, std::uint16_t out) {
    const std::int32_t x3 = 3 * std::int32_t{s} - sum;
    return detail::add_clamp(out, (x3 > lim ? lim : (x3 < -lim ? -lim : x3)) / 3, period_ticks);
  };
  return Compare3{leg(sign_from.a, c.a), leg(sign_from.b, c.b), leg(sign_from.c, c.c)};
}

}  // namespace hinf::foc
