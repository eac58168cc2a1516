// The modulator stage: a dq voltage request -> the three compare values (inverse Park in the
// advanced frame, normalisation by the measured bus, space-vector modulation, dead-time and
// input dead-zone compensation). Returns the values; the HAL glue writes them.
#pragma once

#include <cstdint>

#include "board/board_config.h"
#include "drive/measure.h"
#include "drive/state.h"
#include "fixed/angle.h"
#include "fixed/q.h"
#include "foc/deadtime.h"
#include "foc/transforms.h"
#include "units/per_unit.h"

namespace hinf::drive {

// What a state asks of the modulator this period.
struct Actuation {
  bool zero;          // every leg at 50 % duty (no voltage: gates off, calibration)
  foc::DQ v_pu;       // the limited voltage request, Q1.31 pu
  fx::SinCos frame;   // sin/cos of the frame it acts in (advanced for the delay)
  foc::DQ i_dt_pu;    // the current the dead-time compensation assumes, same frame
  bool all_low = false;  // with zero: every compare value 0 (the three low switches on: the active short)
};
inline constexpr Actuation kZeroVoltage{true, {0, 0}, {0, 0}, {0, 0}, false};
inline constexpr Actuation kActiveShort{true, {0, 0}, {0, 0}, {0, 0}, true};

// Dead-time compensation: the board's dead time, a 12.5 mA ramp (foc/deadtime.h; the ramp width
// gave the smallest worst speed error of the widths tried, firmware/README.md "Design notes").
inline constexpr foc::DeadtimeComp kDeadtime = foc::make_deadtime_comp(board::dead_time_ticks, 0.0125 / pu::kIBase_A);
static_assert(kDeadtime.ok, "dead-time compensation coefficients");

// Every leg at 50 % duty. CALLED IN INTERRUPT CONTEXT.
[[gnu::always_inline]] inline foc::Compare3 zero_vector(std::uint16_t arr) {
  const auto mid = static_cast<std::uint16_t>((arr + 1U) / 2U);
  return foc::Compare3{mid, mid, mid};
}

// Voltage (dq, pu) in the frame sc -> compare values (0 .. arr). v_bus_counts >= kBusUnder_counts
// > 16 (drive/protections.h: the drive is not active below it), so the reciprocal 2^31 / counts
// is in range. CALLED IN INTERRUPT CONTEXT.
[[gnu::always_inline]] inline foc::Compare3 modulate(foc::DQ v_pu, fx::SinCos sc, std::uint16_t v_bus_counts, foc::DQ i_dt_pu, const Config& cfg,
                              std::uint16_t arr) {
  const foc::AlphaBeta ab = foc::inv_park(v_pu, sc);
  // v / v_bus = v_pu * 2^bits / counts = (v_pu * (2^31 / counts)) >> (31 - bits). One UDIV.
  // (r < 2^31 / 16 fits int32: 32 x 32 multiplies, pin32 as in foc::park)
  const auto r = static_cast<std::int32_t>(0x80000000U / v_bus_counts);
  const foc::AlphaBeta n{fx::acc_to_q31(std::int64_t{fx::pin32(ab.alpha)} * r, pu::kAdcToQ31Shift),
                         fx::acc_to_q31(std::int64_t{fx::pin32(ab.beta)} * r, pu::kAdcToQ31Shift)};
  const foc::SvpwmOut s = foc::svpwm(n, arr);
  foc::Compare3 c = cfg.deadtime_comp ? foc::deadtime_compensate(s.compare, i_dt_pu, sc, kDeadtime, arr) : s.compare;
  if (cfg.deadzone_Q16_counts != 0) {
    // dz / v_bus * arr in ticks: dz_Q16 * r / 2^15 = dz / counts in Q32 (truncated; dz_Q16 < 2^24
    // (<= 2 V), r < 2^27: < 2^51), times arr (< 2^16) and rounded from Q32; at most 2^13 ticks.
    const std::int64_t ratio_Q32 = (std::int64_t{cfg.deadzone_Q16_counts} * r) >> 15U;  // both >= 0
    const std::int64_t t = fx::rshift_round(ratio_Q32 * arr, 32U);
    c = foc::deadzone_compensate(s.compare, c, t > 8192 ? 8192 : static_cast<std::int32_t>(t), arr);
  }
  return c;
}

// The stage: the state's request, the zero vector or the active short. CALLED IN INTERRUPT CONTEXT.
[[gnu::always_inline]] inline foc::Compare3 modulate(const Actuation& a, const Sample& s, const Config& cfg, std::uint16_t arr) {
  if (a.zero) return a.all_low ? foc::Compare3{0U, 0U, 0U} : zero_vector(arr);
  return modulate(a.v_pu, a.frame, s.v_bus_counts, a.i_dt_pu, cfg, arr);
}

}  // namespace hinf::drive
