// The drive's state, split by owner, and the names the rest of the firmware uses for it.
//
//   IsrState  written and read by the ISR only (the main loop reads a few words for reports)
//   Config    written by the main loop only while the drive is idle or in fault, when the ISR
//             does not read it (active_short, which the ISR reads in fault: idle only); the two
//             plan slots have their own protocol (below)
//   Shared    what the two sides exchange: single-byte and word atomics, lock-free on Cortex-M0+/M4
//
// Concurrency (single core; the ISR preempts the main loop, never the other way):
//  * Every STATE CHANGE happens in the ISR. The main loop only posts requests (start, stop,
//    clear, a fault code) as single-byte atomic stores; the ISR consumes them at its next period.
//  * A new speed plan while running goes through the reference double buffer: the main loop
//    writes the plan slot the ISR is NOT using, then publishes its index with a release store
//    (ref_pending); the ISR switches when the plan's first period has come (acquire load). The
//    main loop writes again only after the ISR has taken the previous one (ref_pending ==
//    ref_active), so the ISR never reads a half-written plan.
//  * The fault code is stored by the ISR AFTER the gates are off and the snapshot is latched;
//    the main loop reports it.
#pragma once

#include <atomic>
#include <cstdint>

#include "board/board_config.h"
#include "control/feedforward.h"
#include "control/reference.h"
#include "fixed/angle.h"
#include "fixed/q.h"
#include "foc/transforms.h"
#include "motor/motor_config.h"
#include "units/per_unit.h"

namespace hinf::drive {

enum class DriveState : std::uint8_t {
  idle = 0U,         // gates off, waiting for `run`
  offset_cal = 1U,   // gates off, averaging the current channels
  align = 2U,        // gates on, DC current along theta = 0 (ramp to 1 A in 50 ms, hold)
  run = 3U,          // the control law
  stop = 4U,         // gates off, currents decaying, then idle
  fault = 5U,        // gates off until `clear`
  ident = 6U,        // gates on, the identification's excitation (drive/ident.h; after offset_cal)
};

enum class FaultCode : std::uint8_t {
  none = 0U,
  overcurrent = 1U,        // software: |i_x| > 1.1 i_max
  bus_overvoltage = 2U,
  bus_undervoltage = 3U,   // only while active (offset_cal, align, run)
  offset_out_of_range = 4U,
  break_input = 5U,        // hardware trip latched (break input)
  gates_refused = 6U,      // gates_enable() refused when leaving offset calibration
  stall = 7U,              // speed far below omega* with the current command saturated (app/protect.h)
  open_phase = 8U,         // one phase current ~0 while the others carry current (or that sensor stuck at zero)
  table_check = 9U,        // gain table failed its boot check: the drive refuses to run
  watchdog = 10U,          // main loop stopped kicking the watchdog (reported by the back end; an MCU resets)
  command_timeout = 11U,   // keep-alive enabled and no command within its time while active
  loss_of_sync = 12U,      // RUN, sensorless: the frame angle no longer consistent with the back-EMF (app/sync.h)
  phase_sum = 13U,         // ALIGN/RUN: i_a + i_b + i_c != 0 with all low sides conducting: a current path the shunts
                           // miss (a phase shorted to ground), a current offset drifted, a channel stuck (app/protect.h)
  overspeed = 14U,         // |speed| > the board's overspeed_rpm for 5 ms (app/protect.h)
  bus_sensor_stuck = 15U,  // ALIGN/RUN: the bus reading, live in the offset calibration, unchanged for 10 ms (app/protect.h)
  bus_implausible = 16U,   // RUN, design pi: the q voltage the motor needs vs the one applied on the measured bus off by 3/2 (app/sync.h)
};
// The control law of the RUN state (command `design`):
//   pi      current PI + speed PI on the encoder angle (angle `true` only; control/pi_law.h)
//   paper   the paper's (22)/(23) + H-infinity compensator (28)/(29), table paper_20k (20 kHz,
//           L = 359 mH), angle (30) (`estimated`) or the encoder (`true`) (control/paper_law.h)
//   robust  the sensorless observer-compensator, table robust (angle `estimated` only;
//           control/robust_law.h)
//   robust_adapt  the robust observer-compensator with online R and L estimates, table
//           robust_adapt (angle `estimated` only; control/adapt_law.h)
//   paper_without_hinf  the paper's Fig. 3: (22)/(23) with u_d = u_q = 0 (the compensator's
//           output rows zeroed in the prepared gains; its state and the angle (30) still run)
enum class Design : std::uint8_t { pi = 0U, paper = 1U, robust = 2U, paper_without_hinf = 3U, robust_adapt = 4U };

// The one table of fault codes (state.cpp): a name (the enumerator's, used by the protocol
// document, tools/hinfproto.py and the emulator's scenario files) and a description for reports.
inline constexpr std::uint8_t kFaultCodeCount = 17U;  // none .. bus_implausible
const char* fault_name(FaultCode f);  // "overcurrent"; "unknown" outside the table
const char* fault_text(FaultCode f);  // "overcurrent (software)"
const char* state_text(DriveState s);
const char* design_text(Design d);

// Angle of the control frame (command `angle`): the encoder, or the law's own estimate.
enum class AngleSource : std::uint8_t { sensor = 0U, estimated = 1U };

// Reference slots: 0 = paper (31) read in rpm, 1 = read in rad/s (ROM tables, scaled by
// Config::scale_Q24), 2 and 3 = the run-time plan double buffer (drive/setpoint.h).
inline constexpr std::uint8_t kSlotPaperRpm = 0U, kSlotPaperRad = 1U, kSlotPlan0 = 2U, kSlotPlan1 = 3U;

// Timing of the start sequence (periods since `run`, the reference's time base): offset calibration
// first, alignment until 0.3 s (longer for a slowly settling rotor: kAlignEndPeriod below), RUN
// from 0.3 s. The alignment pulls the rotor to theta = 0 from any initial angle before
// the sensorless law starts at omega* = 0; the paper profile (31) starts moving at 0.5 s.
inline constexpr std::uint32_t kAlignRampPeriods = static_cast<std::uint32_t>(0.05 * board::f_pwm_Hz + 0.5);  // 50 ms
inline constexpr std::uint32_t kRunStartPeriod = static_cast<std::uint32_t>(0.3 * board::f_pwm_Hz + 0.5);     // 0.3 s
// The alignment lasts until the rotor has settled, from the motor's constants: its swing about
// theta = 0 decays with the time constant 2 J / F (friction is its only damping with the current
// held), so the alignment ends kAlignSettleTaus of them after the ramp, but never before 0.3 s
// (the default motor: 0.13 s, so 0.3 s) and never after 3 s. Past 0.3 s the reference's time base
// waits (RUN and the reference start as with a settled rotor at 0.3 s).
inline constexpr double kAlignSettleTaus = 6.0;
inline constexpr double kAlignSettle_s = 0.05 + kAlignSettleTaus * 2.0 * motor::J_kgm2 / (motor::F_Nms > 0.0 ? motor::F_Nms : 1e-12);
inline constexpr std::uint32_t kAlignEndPeriod =
    static_cast<std::uint32_t>((kAlignSettle_s < 0.3 ? 0.3 : (kAlignSettle_s > 3.0 ? 3.0 : kAlignSettle_s)) * board::f_pwm_Hz + 0.5);
static_assert(kAlignEndPeriod >= kRunStartPeriod, "the alignment ends at 0.3 s or later");
inline constexpr std::uint32_t kStopPeriods = static_cast<std::uint32_t>(0.01 * board::f_pwm_Hz + 0.5);       // 10 ms, gates off, before idle
inline constexpr double kAlignCurrent_A = 1.0;

// Current-offset calibration: average of 2^kOffsetLog2Periods periods with the gates off; the
// result must lie within kOffsetTolerance_counts of the nominal zero (the board's amp_offset_V).
inline constexpr unsigned kOffsetLog2Periods = 8U;            // 256 periods = 12.8 ms at 20 kHz
inline constexpr std::int32_t kOffsetTolerance_counts = 200;  // ~0.2 A, ~5 % of full scale
inline constexpr fx::q31 kNominalOffset_pu =
    static_cast<fx::q31>(board::current_zero_counts * (1U << pu::kAdcToQ31Shift) + 0.5);
static_assert((1U << kOffsetLog2Periods) < kRunStartPeriod, "offset calibration ends before the alignment ends");

// Configuration the main loop sets (commands) and the ISR reads.
struct Config {
  Design design = Design::pi;
  AngleSource angle = AngleSource::sensor;
  // Dead-time compensation in the modulator (foc/deadtime.h); command `deadtime_comp on|off`.
  // Off only for an inverter without dead time (the emulator's validation mode).
  bool deadtime_comp = true;
  // Input dead-zone compensation (foc/deadtime.h deadzone_compensate): dz in bus-ADC counts,
  // Q16 (0: off); command `deadzone_comp <V>` (0 .. 2 V).
  std::int32_t deadzone_Q16_counts = 0;
  // Safe state of a fault that is not a current fault (drive/sequencer.h state_fault): all switches
  // off, or the active short of the low side; the board file's protection.safe_state, command
  // `safe_state gates_off|active_short`.
  bool active_short = board::safe_state_active_short;
  std::int32_t scale_Q24[2] = {1 << 24, 1 << 24};  // scale of the ROM reference slots, Q8.24
  ctl::RefPlan plan[2] = {};                       // plan slots kSlotPlan0, kSlotPlan1 (double buffer)
};

// Exchanged between the ISR and the main loop (atomics: single-byte / word loads and stores only).
struct Shared {
  // ISR -> main loop
  std::atomic<std::uint32_t> n_published{0U};    // copy of IsrState::n; the record's sequence number
  std::atomic<std::uint8_t> state_published{0U};  // DriveState
  std::atomic<std::uint8_t> fault{0U};            // FaultCode, stored after gates off
  std::atomic<std::uint8_t> ref_active{kSlotPaperRpm};  // the slot the ISR follows
  // scheduling variables of this period for the main loop's gain interpolation (word stores)
  std::atomic<std::int32_t> omega_ref_published_Q16{0};  // omega* (Q15.16 rad/s)
  std::atomic<std::int32_t> i_ref_published_pu{0};       // i* (21), Q1.31 pu
  // main loop -> ISR
  std::atomic<bool> req_start{false}, req_stop{false}, req_clear{false};
  std::atomic<std::uint8_t> ref_pending{kSlotPaperRpm};
  std::atomic<std::uint8_t> req_fault{0U};  // FaultCode to enter at the next period (main-loop detectors), 0 = none
  std::int32_t req_detail = 0;              // its snapshot detail, written before req_fault (release)
  // ISR -> main loop: the faults the ISR's checks found while already in fault, in the order they
  // came (each code once, up to kMaxLaterFaults; the first fault is `fault`), with the bus voltage
  // of that period: entry k is complete when n_later > k (release store after it). Reset by `clear`.
  static constexpr std::uint8_t kMaxLaterFaults = 4U;
  std::atomic<std::uint8_t> n_later{0U};
  std::uint8_t later[kMaxLaterFaults] = {};                 // FaultCode
  std::uint16_t later_v_bus_counts[kMaxLaterFaults] = {};  // bus voltage when it was found, counts
  // ISR -> main loop: ISR calls completed, every state (stored with n_published; wraps after 2^32
  // periods, 2.5 days at 20 kHz).
  std::atomic<std::uint32_t> isr_calls{0U};
  // main loop -> ISR: the reference of the next period, computed ahead by the main loop
  // (drive/setpoint.h ref_ahead): the sample of slot `slot` at period `n` with its scale, and i*
  // (21). Valid for the ISR call that finds isr_calls == tag: no ISR call came between the main
  // loop's reads (isr_calls, n_published, ref_active, the slot, Config) and that call, so the
  // sample is what the ISR would compute for (n, slot); the ISR uses it when they are its own.
  struct RefAhead {
    std::atomic<std::uint32_t> tag{0xFFFFFFFFU};
    std::uint32_t n = 0U;
    std::uint8_t slot = 0U;
    std::uint16_t cursor = 0U;  // the main loop's cursor after the sample (the ISR's from then on)
    ctl::RefSample ref{0, 0, 0};
    ctl::CurrentRef i_ref{0, 0};
  };
  RefAhead ref_ahead;
};

// Owned by the ISR.
struct IsrState {
  DriveState state = DriveState::idle;
  std::uint32_t n = 0U;        // periods since `run` (reference time base)
  std::uint32_t k_state = 0U;  // periods in the current state
  std::uint32_t off_sum[3] = {0U, 0U, 0U};
  fx::q31 offset_pu[3] = {kNominalOffset_pu, kNominalOffset_pu, kNominalOffset_pu};  // Q1.31 pu (nominal until calibrated)
  fx::q31 id_align_pu = 0;
  std::uint32_t align_extra = 0U;      // ALIGN: periods held past kRunStartPeriod (kAlignEndPeriod)
  fx::angle_q32 theta_prev_q32 = 0U;
  bool have_theta = false;
  std::int32_t omega_hat_Q16_radps = 0;  // encoder speed estimate (Q15.16 rad/s mechanical); read by the main loop
  // The speed the drive runs on, for reports (telemetry frame, fault snapshot), Q15.16 rad/s
  // mechanical: sensorless in RUN the control frame's speed / p, else the encoder estimate.
  // Written at the end of each period.
  std::int32_t omega_drive_Q16_radps = 0;
  ctl::RefCursor cursor;
  ctl::RefProfile profile{nullptr, 0U};  // profile of Shared::ref_active (set when it changes)
  foc::DQ v_applied{0, 0};               // the limited voltage of the previous period (applied during this one)
  std::int32_t fault_detail = 0;         // snapshot detail of a fault the ISR detects, set before enter_fault
  bool law_stepped = false;              // the RUN law stepped this period: its commit is due (drive/step.h)
  // One bit per period for the last two compare sets: every leg's low switch conducts at the
  // sample they act on (bit 0: the latest; drive/step.h), for the phase-sum check.
  std::uint8_t low_sides_ok = 0U;
  // The regenerative current limit's integrator (drive/regen.h), Q1.47 V pu in [0, 1 pu]; 0 on entering RUN.
  std::int64_t regen_x = 0;
};

}  // namespace hinf::drive
