// The ISR's protections: the checks that need one comparison per period (break latch, software
// overcurrent, bus over- and undervoltage, overspeed, the phase-sum CUSUM) and the fault the main
// loop's detectors posted
// (app/protect.cpp: stall, open phase, keep-alive, loss of synchronism). A fault found here is
// entered at once by enter_fault (drive/sequencer.h): gates off first, then the snapshot, then the
// code. In fault they keep running: a later fault is latched in order (Shared::later) with the
// bus voltage, so a fault cannot hide the next one. Thresholds at compile time from the board file; the table of codes, conditions and
// measured latencies is in firmware/README.md ("Protections").
#pragma once

#include <atomic>
#include <cstdint>

#include "board/board_config.h"
#include "drive/measure.h"
#include "drive/state.h"
#include "units/per_unit.h"

namespace hinf::drive {

// Software overcurrent: 1.1 x the controller's current limit, below the hardware trip (i_trip_A).
inline constexpr double kSwOvercurrent_A = 1.1 * board::i_max_A;
static_assert(kSwOvercurrent_A < board::i_trip_A, "software trip below the hardware trip");
inline constexpr fx::q31 kSwOvercurrent_pu = pu::amps_pu(kSwOvercurrent_A);
inline constexpr std::uint16_t kBusOver_counts = pu::bus_counts(board::v_bus_max_V);
inline constexpr std::uint16_t kBusUnder_counts = pu::bus_counts(board::v_bus_min_V);
static_assert(kBusUnder_counts > 16U, "undervoltage threshold keeps the modulator's bus reciprocal in range");

// Overspeed: |IsrState::omega_drive_Q16_radps| (Q15.16 rad/s mechanical) above the board's
// overspeed_rpm for kOverspeedPeriods periods in a row (5 ms: longer than the sensorless frame
// speed's excursions at the start of RUN, measured up to ~2 ms; a rotor driven by its load gains
// only ~5 % of speed in that time).
inline constexpr std::int32_t kOverspeed_Q16 = static_cast<std::int32_t>(board::overspeed_rpm * 6.283185307179586 / 60.0 * 65536.0 + 0.5);
static_assert(board::overspeed_rpm * 6.283185307179586 / 60.0 < 32767.0, "overspeed limit fits Q15.16");
inline constexpr std::uint16_t kOverspeedPeriods = static_cast<std::uint16_t>(pu::kPwmPeriodsPerSecond / 200U);

// Phase sum: at the sample (the counter peak) every leg's low switch conducts, so the three
// low-side shunts carry the three phase currents and i_a + i_b + i_c = 0 (no neutral). A residual
// is a current the shunts miss (a phase shorted to ground bypasses its shunt while its low switch
// conducts), a current offset that drifted since the calibration or a channel stuck. CUSUM of
// |residual| - floor, fault above the limit: floor 0.1 A, above the mean |residual| of the
// noisiest scenario (0.053 A rms per channel, fig. 6: mean 0.073 A), which keeps the sum's drift
// negative; limit 2 A x periods: a residual of 0.15 A (an offset drift of ~150 counts) trips in
// 40 periods (2 ms), 0.6 A in 4, and the noise's CUSUM exceeds it with a probability ~e^-36.
// Formats: the residual and both levels Q3.29 pu (each phase >> 2: the sum of three cannot overflow).
inline constexpr double kPhaseSumFloor_A = 0.1;
inline constexpr double kPhaseSumLimit_A_periods = 2.0;
inline constexpr std::int32_t kPhaseSumFloor = pu::amps_pu(kPhaseSumFloor_A) >> 2;
inline constexpr std::int32_t kPhaseSumLimit = pu::amps_pu(kPhaseSumLimit_A_periods) >> 2;
static_assert(kPhaseSumLimit < (1 << 30), "CUSUM + one residual (< 3 * 2^29) stays below 2^31");
// A leg's low switch conducts at the peak when its compare value ends the high pulse two dead
// times before it (the dead time, then the switch's turn-on and the sample-and-hold).
inline constexpr std::uint16_t kLowSideMargin_ticks = static_cast<std::uint16_t>(2U * board::dead_time_ticks);

// The offset calibration, alignment and RUN drive current: a bus undervoltage trips there only.
constexpr bool active(DriveState s) { return s == DriveState::offset_cal || s == DriveState::align || s == DriveState::run; }

// Phase-sum CUSUM step (see kPhaseSumFloor); true (and the residual in ADC counts as the
// snapshot detail) when it passes the limit. CALLED IN INTERRUPT CONTEXT.
[[gnu::always_inline]] inline bool phase_sum_trips(const Sample& s, IsrState& st) {
  const std::int32_t r = (s.i_a_pu >> 2) + (s.i_b_pu >> 2) + (s.i_c_pu >> 2);
  const std::int32_t c = st.sum_cusum + (r < 0 ? -r : r) - kPhaseSumFloor;
  st.sum_cusum = c > 0 ? c : 0;
  if (st.sum_cusum <= kPhaseSumLimit) return false;
  st.fault_detail = r >> (pu::kAdcToQ31Shift - 2U);
  return true;
}

// The period's fault, in this order: the break latch (Power port, drive/drive.h), software
// overcurrent on any phase, bus overvoltage, bus undervoltage (active states), overspeed (the
// previous period's speed, kOverspeedPeriods in a row), the phase sum (ALIGN and RUN, when the last two compare sets left
// every low switch on at the sample), a fault posted by the main loop; else none.
// (Before the offset calibration the currents use the board file's nominal zero.)
// CALLED IN INTERRUPT CONTEXT.
template <class Power>
[[gnu::always_inline]] inline FaultCode isr_check(const Sample& s, Power& pw, IsrState& st, const Shared& sh) {
  constexpr fx::q31 kI = kSwOvercurrent_pu;
  if (pw.break_latched()) return FaultCode::break_input;
  if (s.i_a_pu > kI || s.i_a_pu < -kI || s.i_b_pu > kI || s.i_b_pu < -kI || s.i_c_pu > kI || s.i_c_pu < -kI) {
    return FaultCode::overcurrent;
  }
  if (s.v_bus_counts > kBusOver_counts) return FaultCode::bus_overvoltage;
  if (active(st.state) && s.v_bus_counts < kBusUnder_counts) return FaultCode::bus_undervoltage;
  if (st.omega_drive_Q16_radps > kOverspeed_Q16 || st.omega_drive_Q16_radps < -kOverspeed_Q16) {
    if (++st.overspeed_periods >= kOverspeedPeriods) return FaultCode::overspeed;
  } else {
    st.overspeed_periods = 0U;
  }
  if ((st.state == DriveState::align || st.state == DriveState::run) && st.low_sides_ok == 3U && phase_sum_trips(s, st)) {
    return FaultCode::phase_sum;
  }
  return static_cast<FaultCode>(sh.req_fault.load(std::memory_order_relaxed));
}

}  // namespace hinf::drive
