// The firmware application's shared state: drive state machine, configuration, reference
// buffers. Internal to firmware/app (app.cpp = ISR, commands.cpp = main loop); tests read it.
//
// Concurrency (single core; the ISR preempts the main loop, never the other way):
//  * Every STATE CHANGE happens in the ISR. The main loop only posts requests (start, stop,
//    clear) as single-byte atomic stores; the ISR consumes them at its next period.
//  * Configuration (reference kind, unit, scale, limits, design) is written by the main loop
//    only while the drive is idle or in fault, when the ISR does not read it.
//  * A new speed plan while running goes through the reference double buffer: the main loop
//    writes the plan slot the ISR is NOT using, then publishes its index with a release store
//    (ref_pending); the ISR switches when the plan's first period has come (acquire load). The
//    main loop writes again only after the ISR has taken the previous one (ref_pending ==
//    ref_active), so the ISR never reads a half-written plan.
//  * The fault code is stored by the ISR AFTER the gates are off; the main loop reports it.
#pragma once

#include <atomic>
#include <cstdint>

#include "app/frames.h"  // framed protocol state (member `frames`)
#include "app/scaling.h"
#include "control/reference.h"
#include "fixed/angle.h"
#include "fixed/q.h"

namespace hinf::app {

enum class DriveState : std::uint8_t {
  idle = 0U,         // gates off, waiting for `run`
  offset_cal = 1U,   // gates off, averaging the current channels
  align = 2U,        // gates on, DC current along theta = 0 (ramp to 1 A in 50 ms, hold)
  run = 3U,          // the control law
  stop = 4U,         // gates off, currents decaying, then idle
  fault = 5U,        // gates off until `clear`
};

enum class FaultCode : std::uint8_t {
  none = 0U,
  overcurrent = 1U,        // software: |i_x| > 1.1 i_max
  bus_overvoltage = 2U,
  bus_undervoltage = 3U,   // only while active (offset_cal, align, run)
  offset_out_of_range = 4U,
  break_input = 5U,        // hardware trip latched (break input)
  gates_refused = 6U,      // gates_enable() refused when leaving offset calibration
  stall = 7U,              // speed far below omega* with the current command saturated (protect.h)
  open_phase = 8U,         // one phase current ~0 while the others carry current (or that sensor stuck at zero)
  table_check = 9U,        // gain table failed its boot check: the drive refuses to run
  watchdog = 10U,          // main loop stopped kicking the watchdog (reported by the back end; an MCU resets)
  command_timeout = 11U,   // keep-alive enabled and no command within its time while active
  loss_of_sync = 12U,      // RUN, sensorless: the frame angle no longer consistent with the back-EMF (app/sync.h)
};
const char* fault_text(FaultCode f);
const char* state_text(DriveState s);

// The control law of the RUN state (command `design`):
//   pi      current PI + speed PI on the encoder angle (bring-up; angle `true` only)
//   paper   the paper's (22)/(23) + H-infinity compensator (28)/(29), table paper_20k (20 kHz,
//           L = 359 mH), angle (30) (`estimated`) or the encoder (`true`)
//   robust  design.md's sensorless observer-compensator, table robust (angle `estimated` only)
//   paper_without_hinf  the paper's Fig. 3: (22)/(23) with u_d = u_q = 0 (the compensator's
//           output rows zeroed in the prepared gains; its state and the angle (30) still run)
enum class Design : std::uint8_t { pi = 0U, paper = 1U, robust = 2U, paper_without_hinf = 3U };
const char* design_text(Design d);
// Angle of the control frame (command `angle`): the encoder, or the law's own estimate.
enum class AngleSource : std::uint8_t { sensor = 0U, estimated = 1U };

// Reference slots: 0 = paper (31) read in rpm, 1 = read in rad/s (ROM tables, scaled by
// scale_Q24), 2 and 3 = the run-time plan double buffer.
inline constexpr std::uint8_t kSlotPaperRpm = 0U, kSlotPaperRad = 1U, kSlotPlan0 = 2U, kSlotPlan1 = 3U;

// Timing of the start sequence (periods since `run`): offset calibration first, alignment until
// 0.3 s, RUN from 0.3 s (design.md's robust start; the paper profile starts moving at 0.5 s).
inline constexpr std::uint32_t kAlignRampPeriods = 1000U;   // 50 ms at 20 kHz
inline constexpr std::uint32_t kRunStartPeriod = 6000U;     // 0.3 s at 20 kHz
inline constexpr std::uint32_t kStopPeriods = 200U;         // 10 ms with gates off before idle
inline constexpr double kAlignCurrent_A = 1.0;

struct Drive {
  // ISR-owned
  DriveState state = DriveState::idle;
  std::uint32_t n = 0U;              // periods since `run` (reference time base)
  std::uint32_t k_state = 0U;        // periods in the current state
  std::uint32_t off_sum[3] = {0U, 0U, 0U};
  fx::q31 offset_pu[3] = {kNominalOffset_pu, kNominalOffset_pu, kNominalOffset_pu};  // Q1.31 pu (nominal until calibrated)
  fx::q31 id_align_pu = 0;
  fx::angle_q32 theta_prev_q32 = 0U;
  bool have_theta = false;
  std::int32_t omega_hat_Q16_radps = 0;  // encoder speed estimate (Q15.16 rad/s mechanical)
  // The speed the drive runs on, for reports (telemetry frame, fault snapshot), Q15.16 rad/s
  // mechanical: sensorless in RUN the control frame's speed / p, else the encoder estimate.
  // ISR-written at the end of each period.
  std::int32_t omega_drive_Q16_radps = 0;
  ctl::RefCursor cursor;
  std::uint8_t probe_rr = 0U;        // round-robin index of the diagnostic probe (app.cpp publish)
  ctl::RefProfile profile{nullptr, 0U};  // profile of ref_active (set when it changes)
  std::atomic<std::uint8_t> ref_active{kSlotPaperRpm};  // written by the ISR only
  // shared (atomics: single-byte / word loads and stores only, lock-free on Cortex-M0+/M4)
  std::atomic<std::uint32_t> n_published{0U};  // copy of n for the main loop
  std::atomic<std::uint8_t> state_published{0U};
  std::atomic<std::uint8_t> fault{0U};         // FaultCode, stored after gates off
  std::atomic<bool> req_start{false}, req_stop{false}, req_clear{false};
  std::atomic<std::uint8_t> ref_pending{kSlotPaperRpm};
  // scheduling variables of this period for the main loop's gain interpolation (word stores)
  std::atomic<std::int32_t> omega_ref_published_Q16{0};  // omega* (Q15.16 rad/s)
  std::atomic<std::int32_t> i_ref_published_pu{0};       // i* (21), Q1.31 pu
  // main-loop-owned configuration (read by the ISR only while not idle: see top)
  std::int32_t scale_Q24[2] = {1 << 24, 1 << 24};
  std::uint8_t ref_start_slot = kSlotPaperRpm;  // slot selected by `ref`, armed by `run`
  Design design = Design::pi;
  AngleSource angle = AngleSource::sensor;
  // Dead-time compensation in the modulator (foc/deadtime.h); command `deadtime_comp on|off`
  // (idle only). Off only for an inverter without dead time (the emulator's validation mode).
  bool deadtime_comp = true;
  // Input dead-zone compensation (foc/deadtime.h deadzone_compensate): dz in bus-ADC counts,
  // Q16 (0: off); command `deadzone_comp <V>` (idle only, 0 .. 2 V).
  std::int32_t deadzone_Q16_counts = 0;
  ctl::RefPlan plan[2] = {};
  ctl::RefLimits limits{1000 * 4096, 100000 * 256};  // 1000 rad/s^2, 1e5 rad/s^3 (command `limits`)
  std::int32_t constant_target_Q16 = 0;
  bool speed_cmd_pending = false;       // a `speed` command waiting for the double buffer
  std::int32_t speed_cmd_target_Q16 = 0;
  bool constant_ref = false;
  bool fault_reported = false;
  bool tables_ok = false;  // the boot check of the gain tables passed (init())
  // framed protocol front end and telemetry snapshot (frames.h: ownership rules there)
  FramesState frames;
};

Drive& drive();
// Reference profile of a slot (ROM table or plan buffer).
ctl::RefProfile slot_profile(std::uint8_t slot);
// Sample of a slot at period n with the slot's scale (CALLED IN INTERRUPT CONTEXT; also used by
// the main loop with its own cursor).
ctl::RefSample slot_sample(std::uint8_t slot, std::uint32_t n, ctl::RefCursor& cursor);

// Main loop: commands (commands.cpp).
void poll_commands();
void report_events();

}  // namespace hinf::app
