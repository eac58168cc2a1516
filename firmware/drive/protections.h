// The ISR's protections: the checks that need one comparison per period (break latch, software
// overcurrent, bus over- and undervoltage) and the fault the main loop's detectors posted
// (app/protect.cpp: stall, open phase, keep-alive, loss of synchronism). A fault found here is
// entered at once by enter_fault (drive/sequencer.h): gates off first, then the snapshot, then the
// code. Thresholds at compile time from the board file; the table of codes, conditions and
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

// The offset calibration, alignment and RUN drive current: a bus undervoltage trips there only.
constexpr bool active(DriveState s) { return s == DriveState::offset_cal || s == DriveState::align || s == DriveState::run; }

// The period's fault, in this order: the break latch (Power port, drive/drive.h), software
// overcurrent on any phase, bus overvoltage, bus undervoltage (active states), a fault posted by
// the main loop; else none.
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
