// The modulator stage: a dq voltage request -> the three compare values (inverse Park in the
// advanced frame, normalisation by the measured bus, space-vector modulation, dead-time and
// input dead-zone compensation). Returns the values; the HAL glue writes them.
#pragma once

#include <cstdint>

#include "board/board_config.h"
#include "control/paper_constants.h"
#include "drive/image.h"
#include "drive/measure.h"
#include "drive/state.h"
#include "fixed/angle.h"
#include "fixed/q.h"
#include "foc/deadtime.h"
#include "foc/transforms.h"
#include "motor/motor_config.h"
#include "units/per_unit.h"

namespace hinf::drive {

// Which coefficients of the dead-time compensation (below) a period uses: how well its current is
// known. The modulator applies each set as a compile-time constant (constant shifts and factors,
// one inlined copy per set: ~100 instructions a period fewer than coefficients read through a
// pointer; out-of-line copies for the two rarer sets cost every design ~35 more, isr_icount).
enum class DtComp : std::uint8_t { predictor, law, paper };

// What a state asks of the modulator this period.
struct Actuation {
  bool zero;          // every leg at 50 % duty (no voltage: gates off, calibration)
  foc::DQ v_pu;       // the limited voltage request, Q1.31 pu
  fx::SinCos frame;   // sin/cos of the frame it acts in (advanced for the delay)
  foc::DQ i_dt_pu;    // the current the dead-time compensation assumes, same frame
  DtComp dtc;         // its coefficients (one of the three below: how well that current is known)
  bool all_low = false;  // with zero: every compare value 0 (the three low switches on: the active short)
};

// Dead-time compensation (foc/deadtime.h): each leg's two switching edges, their currents from
// the interval's mean current and the PWM ripple, a ramp per edge as wide as that current is
// known (measured with `hil run --inverter-record`, firmware/README.md "Design notes"): 3 mA for
// a law's own prediction (LawOutput::has_i_dt, an observer's: ~1.7 mA rms near zero), 8 mA for
// the current predictor (control/feedforward.h, 2.6 mA rms); the sign model itself is exact
// beyond 5 mA of edge current. The ripple scales with 1/L: the paper design's 359 mH motor has
// its own coefficients (a hundredth of the ripple).
constexpr foc::DeadtimeComp dt_comp(double band_A, double L_H) {
  return foc::make_deadtime_comp(board::dead_time_ticks, band_A / pu::kIBase_A, board::pwm_arr_ticks, board::bus_V_per_count, L_H,
                                 pu::kIBase_A, board::f_timer_Hz);
}
inline constexpr foc::DeadtimeComp kDeadtimeLaw = dt_comp(0.003, motor::L_H);
inline constexpr foc::DeadtimeComp kDeadtime = dt_comp(0.008, motor::L_H);
inline constexpr foc::DeadtimeComp kDeadtimePaper = dt_comp(0.008, ctl::kPaper20kDesign.L_H);
static_assert(kDeadtimeLaw.ok && kDeadtime.ok && kDeadtimePaper.ok, "dead-time compensation coefficients");
inline constexpr Actuation kZeroVoltage{true, {0, 0}, {0, 0}, {0, 0}, DtComp::predictor, false};
inline constexpr Actuation kActiveShort{true, {0, 0}, {0, 0}, {0, 0}, DtComp::predictor, true};

// Every leg at 50 % duty. CALLED IN INTERRUPT CONTEXT.
[[gnu::always_inline]] inline foc::Compare3 zero_vector(std::uint16_t arr) {
  const auto mid = static_cast<std::uint16_t>((arr + 1U) / 2U);
  return foc::Compare3{mid, mid, mid};
}

// Voltage (dq, pu) in the frame sc -> compare values (0 .. arr). v_bus_counts >= kBusUnder_counts
// > 16 (drive/protections.h: the drive is not active below it), so the reciprocal 2^31 / counts
// is in range. CALLED IN INTERRUPT CONTEXT.
[[gnu::always_inline]] inline foc::Compare3 modulate(foc::DQ v_pu, fx::SinCos sc, std::uint16_t v_bus_counts, foc::DQ i_dt_pu,
                                                    DtComp dtc, const Config& cfg, std::uint16_t arr) {
  const foc::AlphaBeta ab = foc::inv_park(v_pu, sc);
  // v / v_bus = v_pu * 2^bits / counts = (v_pu * (2^31 / counts)) >> (31 - bits). One UDIV.
  // (r < 2^31 / 16 fits int32: 32 x 32 multiplies, pin32 as in foc::park)
  const auto r = static_cast<std::int32_t>(0x80000000U / v_bus_counts);
  const foc::AlphaBeta n{fx::acc_to_q31(std::int64_t{fx::pin32(ab.alpha)} * r, pu::kAdcToQ31Shift),
                         fx::acc_to_q31(std::int64_t{fx::pin32(ab.beta)} * r, pu::kAdcToQ31Shift)};
  const foc::SvpwmOut s = foc::svpwm(n, arr);
  foc::Compare3 c = s.compare;
  if (cfg.deadtime_comp) {
    // (the paper set only in an image that carries the paper design, drive/image.h)
    switch (dtc) {
      case DtComp::law: c = foc::deadtime_compensate(s.compare, i_dt_pu, sc, kDeadtimeLaw, arr, v_bus_counts); break;
      case DtComp::paper:
        if constexpr (image::kPaper) c = foc::deadtime_compensate(s.compare, i_dt_pu, sc, kDeadtimePaper, arr, v_bus_counts);
        break;
      case DtComp::predictor:
      default: c = foc::deadtime_compensate(s.compare, i_dt_pu, sc, kDeadtime, arr, v_bus_counts); break;
    }
  }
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
  return modulate(a.v_pu, a.frame, s.v_bus_counts, a.i_dt_pu, a.dtc, cfg, arr);
}

}  // namespace hinf::drive
