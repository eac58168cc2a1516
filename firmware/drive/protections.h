// The ISR's protections: the checks that need one comparison per period (break latch, software
// overcurrent, bus over- and undervoltage) and the fault the main loop's detectors posted
// (app/protect.cpp: stall, open phase, phase sum, overspeed, keep-alive, loss of synchronism). A fault found here is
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

// Overspeed: the board's overspeed_rpm in Q15.16 rad/s mechanical (the main loop's detector,
// app/protect.h, and the checks in fault, drive/sequencer.h).
inline constexpr std::int32_t kOverspeed_Q16 = static_cast<std::int32_t>(board::overspeed_rpm * 6.283185307179586 / 60.0 * 65536.0 + 0.5);
static_assert(board::overspeed_rpm * 6.283185307179586 / 60.0 < 32767.0, "overspeed limit fits Q15.16");

// Phase sum (the main loop's check, app/protect.h): at the sample (the counter peak) every leg's
// low switch conducts, so the three low-side shunts carry the three phase currents and
// i_a + i_b + i_c = 0. The record says whether that held for its sample
// (PeriodRecord::Measured::low_sides_on, from IsrState::low_sides_ok).
// A leg's low switch conducts at the peak when its compare value ends the high pulse two dead
// times before it (the dead time, then the switch's turn-on and the sample-and-hold).
inline constexpr std::uint16_t kLowSideMargin_ticks = static_cast<std::uint16_t>(2U * board::dead_time_ticks);

// The offset calibration, alignment, RUN and identification drive current: a bus undervoltage trips there only.
constexpr bool active(DriveState s) {
  return s == DriveState::offset_cal || s == DriveState::align || s == DriveState::run || s == DriveState::ident;
}

// The period's fault, in this order: the break latch (Power port, drive/drive.h), software
// overcurrent on any phase, bus overvoltage, bus undervoltage (active states), a fault posted by
// the main loop (stall, open phase, phase sum, overspeed, keep-alive, loss of synchronism); else none.
// (Before the offset calibration the currents use the board file's nominal zero.)
// CALLED IN INTERRUPT CONTEXT.
template <class Power>
[[gnu::always_inline]] inline FaultCode isr_check(const Sample& s, Power& pw, DriveState st, const Shared& sh) {
  constexpr fx::q31 kI = kSwOvercurrent_pu;
  if (pw.break_latched()) return FaultCode::break_input;
  if (s.i_a_pu > kI || s.i_a_pu < -kI || s.i_b_pu > kI || s.i_b_pu < -kI || s.i_c_pu > kI || s.i_c_pu < -kI) {
    return FaultCode::overcurrent;
  }
  if (s.v_bus_counts > kBusOver_counts) return FaultCode::bus_overvoltage;
  if (active(st) && s.v_bus_counts < kBusUnder_counts) return FaultCode::bus_undervoltage;
  return static_cast<FaultCode>(sh.req_fault.load(std::memory_order_relaxed));
}

}  // namespace hinf::drive
