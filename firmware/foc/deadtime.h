// Dead-time compensation in the modulator (what was measured and tried: firmware/README.md,
// "Design notes").
//
// Why: during the dead time Td both switches of a leg are off and the phase follows the diode
// that conducts, i.e. the sign of the phase current AT THAT EDGE. With the centre-aligned counter
// (period 2 ARR ticks, high side on while the counter is below compare c) each leg's high pulse
// is centred on the valley: its low switch turns off at valley - c (the current there: i_lo) and
// its high switch at valley + c (i_hi). A current into the motor at the low switch's turn-off
// delays the high side by Td (the low diode holds the phase at 0 V); a current out of the motor
// at the high switch's turn-off keeps the phase at the bus for Td (the high diode). In compare
// units each edge is worth Td / 2 ticks of one sign, so the compensation is
//     compare += Td/4 (sat(i_lo / w) + sat(i_hi / w)),   sat(x) = clamp(x, -1, 1)
// where the narrow ramp w covers the partial conduction near zero (the diode current reaches zero
// inside the dead time; measured on the emulator's inverter (`hil run --inverter-record`): the
// sign model is exact for edge currents beyond 5 mA). The edge currents differ from the
// interval's mean current i by the PWM ripple, which follows from the three compare values:
//     i_hi = i + rho,  i_lo = i - rho,  rho = (Vdc tick / (3 ARR L)) Y,
//     Y = ARR (2 c - sum_{j != k} min(c_j, c)) - c (3 c - c_a - c_b - c_c)
// (phase k's voltage integrated from the valley to its own turn-off, less its period mean; the
// other legs' switching states from their compare values). Measured: rho predicts the edges to
// 2 mA rms against a ripple of 11 mA rms; on the robust Fig. 4 run the per-crossing residual
// falls from 27..37 to 8..11 uV s (DESIGN_NOTES of tests/ref_law). Rounding the sum once,
// half up, leaves the full correction of +-Td/2 = +-42.5 ticks as 43 / -42: a common-mode half
// tick, which the star-connected motor does not see (the integer half of Td did: 3.8 mV).
//
// Formats: compare values in timer ticks (uint16, 0..period, ARR <= 2^13); currents Q1.31 pu of
// the firmware's current base (units/per_unit.h) in, Q2.30 inside; Y int32 (|Y| <= 4 ARR^2 <= 2^28); rho Q2.30 =
// ((Y v_bus_counts) m_rho) >> rho_shift (|Y counts| < 2^40, m_rho < 2^21: < 2^61); each edge
// term in Q16 ticks = (x g) >> g_shift (|x| < 2^31, g < 2^31), clamped to +-Td/4; the sum rounded
// half up to ticks. Overflow: none inside the stated ranges; each compare value is clamped to
// [0, period_ticks]. Stateless. CALLED IN INTERRUPT CONTEXT.
#pragma once

#include <cstdint>

#include "fixed/q.h"
#include "foc/transforms.h"

namespace hinf::foc {

struct DeadtimeComp {
  std::int32_t g;             // edge ramp: Q16 ticks per Q2.30 current = g 2^-g_shift
  std::uint8_t g_shift;       // 0..62
  std::int32_t clamp_q16;     // Td / 4 in Q16 ticks (one edge's full correction)
  std::int32_t m_rho;         // ripple: rho Q2.30 = ((Y counts) m_rho) >> rho_shift
  std::uint8_t rho_shift;     // 16..62
  bool ok;                    // false: an argument out of range (the caller static_asserts ok)
};

// Coefficients from the dead time (ticks), the edge ramp's half-width w (pu of the current base,
// > 0), the auto-reload value (ticks, <= 2^13), the bus volts per ADC count, the motor's
// inductance, the current base and the timer clock. COMPILE TIME ONLY (uses double).
constexpr DeadtimeComp make_deadtime_comp(std::uint16_t td_ticks, double w_pu, std::uint16_t arr_ticks, double bus_V_per_count,
                                          double L_H, double i_base_A, double f_timer_Hz) {
  DeadtimeComp c{0, 0U, 0, 0, 16U, false};
  if (!(w_pu > 0.0) || w_pu > 1.0 || td_ticks == 0U || arr_ticks == 0U || arr_ticks > 8192U || !(bus_V_per_count > 0.0) ||
      !(L_H > 0.0) || !(i_base_A > 0.0) || !(f_timer_Hz > 0.0)) {
    return c;
  }
  // ramp: Td / (4 w) ticks per pu = Td / (4 w) 2^16 / 2^30 Q16 ticks per Q2.30 LSB
  double g = static_cast<double>(td_ticks) / (4.0 * w_pu) / 16384.0;
  int gs = 0;
  while (g < 1073741824.0 && gs < 62) {  // |g| in [2^30, 2^31)
    g *= 2.0;
    ++gs;
  }
  // ripple: pu per (Y count) in Q2.30
  double r = bus_V_per_count / f_timer_Hz / (3.0 * static_cast<double>(arr_ticks) * L_H * i_base_A) * 1073741824.0;
  int rs = 0;
  while (r < 1048576.0 && rs < 62) {  // m_rho in [2^20, 2^21)
    r *= 2.0;
    ++rs;
  }
  if (g >= 2147483648.0 || rs < 16 || r >= 2097152.0) return c;
  c.g = static_cast<std::int32_t>(g + 0.5 < 2147483647.0 ? g + 0.5 : 2147483647.0);
  c.g_shift = static_cast<std::uint8_t>(gs);
  c.clamp_q16 = static_cast<std::int32_t>(td_ticks) * 16384;
  c.m_rho = static_cast<std::int32_t>(r + 0.5);
  c.rho_shift = static_cast<std::uint8_t>(rs);
  c.ok = true;
  return c;
}

// Inline (header): with the drive's constexpr coefficients (drive/modulator.h) the shifts are
// compile-time constants in the ISR.

// One edge's correction in Q16 ticks: clamp(x Td / (4 w), +-Td/4), x Q2.30. CALLED IN INTERRUPT CONTEXT.
[[gnu::always_inline]] inline std::int32_t deadtime_edge_q16(std::int32_t x, const DeadtimeComp& k) {
  const std::int64_t t = (std::int64_t{x} * k.g) >> k.g_shift;  // arithmetic shift (floor)
  if (k.g_shift >= 31U) {
    // 0 < g < 2^31: |x g| < 2^62, so t fits int32 and the clamp compares one word (the same value)
    const auto t32 = static_cast<std::int32_t>(t);
    return t32 > k.clamp_q16 ? k.clamp_q16 : (t32 < -k.clamp_q16 ? -k.clamp_q16 : t32);
  }
  return t > k.clamp_q16 ? k.clamp_q16 : (t < -k.clamp_q16 ? -k.clamp_q16 : static_cast<std::int32_t>(t));
}

// The ripple of leg c against the others (Q2.30 pu, see top). CALLED IN INTERRUPT CONTEXT.
[[gnu::always_inline]] inline std::int32_t deadtime_ripple(std::int32_t c, std::int32_t o1, std::int32_t o2, std::int32_t sum, std::int32_t arr,
                                    std::int32_t v_bus_counts, const DeadtimeComp& k) {
  const std::int32_t y = arr * (2 * c - (o1 < c ? o1 : c) - (o2 < c ? o2 : c)) - c * (3 * c - sum);
  return static_cast<std::int32_t>((std::int64_t{y} * v_bus_counts * k.m_rho) >> k.rho_shift);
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

// Adds the compensation to each leg's compare value (see top) for the interval's mean current
// i_dq (Q1.31 pu) in the frame at sin/cos sc, the compare values c (the ideal bridge's, before the
// compensation: the ripple is theirs) and the bus in ADC counts. The phase currents a = alpha,
// b, c = -alpha/2 +- (sqrt3/2) beta are formed at half scale (Q2.30, truncated: 2^-30 pu steps;
// |i| <= 1 pu keeps every product and phase in int32; the ripple adds < 0.2 pu). CALLED IN
// INTERRUPT CONTEXT.
[[gnu::always_inline]] inline Compare3 deadtime_compensate(Compare3 c, DQ i_dq, fx::SinCos sc, const DeadtimeComp& k, std::uint16_t period_ticks,
                                    std::uint16_t v_bus_counts) {
  // (the int64 products fit; >> 32 of a signed value: arithmetic on every target (GCC, Clang))
  // (fx::pin32: each operand multiplied as an int32, SMULL/SMLAL, wherever the caller computed it)
  const auto hi = [](std::int64_t v) { return static_cast<std::int32_t>(v >> 32U); };
  const std::int32_t id = fx::pin32(i_dq.d), iq = fx::pin32(i_dq.q), sn = fx::pin32(sc.sin), cs = fx::pin32(sc.cos);
  const std::int32_t alpha = hi(std::int64_t{id} * cs - std::int64_t{iq} * sn);  // Q2.30
  const std::int32_t beta = hi(std::int64_t{id} * sn + std::int64_t{iq} * cs);
  const std::int32_t hb = hi(std::int64_t{beta} * detail::kHalfSqrt3Q31 * 2);                    // (sqrt3/2) beta, Q2.30
  const std::int32_t half_alpha = alpha / 2;
  const std::int32_t ca = c.a, cb = c.b, cc = c.c, sum = ca + cb + cc, arr = period_ticks, vb = v_bus_counts;
  const auto leg = [&](std::int32_t i, std::int32_t self, std::int32_t o1, std::int32_t o2) {
    const std::int32_t rho = deadtime_ripple(self, o1, o2, sum, arr, vb, k);
    const std::int32_t t = deadtime_edge_q16(i + rho, k) + deadtime_edge_q16(i - rho, k);  // |.| <= Td 2^15
    return (t + 32768) >> 16;                                                                 // half up
  };
  return Compare3{detail::add_clamp(c.a, leg(alpha, ca, cb, cc), period_ticks),
                  detail::add_clamp(c.b, leg(hb - half_alpha, cb, ca, cc), period_ticks),
                  detail::add_clamp(c.c, leg(-hb - half_alpha, cc, ca, cb), period_ticks)};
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
