// Protections of the firmware application, main-loop side: the detectors that need more than
// one comparison per period (stall, open phase, phase sum, overspeed, bus channel stuck, command keep-alive), the boot check of the gain
// tables, the watchdog kick, the fault report and the conditions under which `clear` is accepted.
// The per-period threshold checks (break, software overcurrent, bus over/under-voltage), the
// fault entry (gates off first) and the snapshot latch are the ISR's (drive/protections.h,
// drive/sequencer.h).
//
// Division of work (firmware/README.md, "Protections", has the table of codes, conditions,
// thresholds and latencies):
//  * ISR, every period (CALLED IN INTERRUPT CONTEXT): the period's record (drive/record.h) holds
//    the measured currents and bus voltage and the control signals; at the end of the period the
//    ISR publishes the period counter Shared::n_published (release), which serves as the
//    record's sequence number (it advances every period while the drive is active, which is when
//    the detectors run; it restarts at 0 with `run`). A fault posted by the main loop
//    (Shared::req_fault) is entered by the ISR at its next period like one of its own.
//  * Main loop (protect_background): reads each new record (sequence-number protocol: copy, then
//    check the number did not change; the state and the encoder speed estimate are read in the
//    same copy), runs the slow detectors and posts a fault code for the ISR (protect_post).
//    Gate-off latency of a main-loop fault: detection + at most one period.
//  * The snapshot is the record of the period in which the ISR entered the fault: for the ISR's
//    own checks, the values that tripped; for a posted fault, the period after the detection.
//
// Concurrency: single core; the ISR preempts the main loop, never the reverse. The ISR writes
// the record and the snapshot; the main loop writes req_fault (and req_detail before it).
#pragma once

#include <atomic>
#include <cstdint>

#include "app/app_state.h"
#include "drive/drive.h"
#include "drive/protections.h"
#include "drive/record.h"
#include "fixed/q.h"
#include "units/per_unit.h"

namespace hinf::app {

// ---- thresholds (compile time, from the board file) ----------------------------------------
// Bus hysteresis: a bus fault may be cleared only once the bus is back inside the window by this
// margin (2 V, about 4 % of the 48 V nominal: above the ADC noise and the ripple of a source with
// series resistance, so a bus sitting at a threshold cannot toggle the drive).
inline constexpr double kBusHysteresis_V = 2.0;
inline constexpr std::uint16_t kBusOverClear_counts = pu::bus_counts(board::v_bus_max_V - kBusHysteresis_V);
inline constexpr std::uint16_t kBusUnderClear_counts = pu::bus_counts(board::v_bus_min_V + kBusHysteresis_V);
static_assert(kBusUnderClear_counts < kBusOverClear_counts, "bus window wider than twice the hysteresis");

// Stall: |omega*| >= 20 rad/s, the drive at a limit (the q current command, or the measured
// current's magnitude, >= 95 % of i_max: a law without a speed loop, robust_adapt, holds its
// current limit instead of saturating a command; or, sensorless, the voltage request limited: a
// low bus caps a locked rotor's current below i_max, 6.8 V / 4.3 ohm at 12 V, where the encoder
// drive's speed loop saturates its command instead) and the speed the drive runs on
// (the encoder's,
// or the estimate; low-passed, tau 3.2 ms: a sensorless estimate that swings about a locked
// rotor's zero counts by its mean) below a quarter of omega* in the reference's direction
// (stopped or driven backwards): an up/down count (+1 per such period, -1 per other one, down to
// 0) reaching 20 ms trips, so a locked rotor whose current or estimate flickers out of the
// condition still trips. 20 ms: the speed loop (150 Hz) saturates within a few ms of a lock; a
// healthy start saturates too but the rotor then follows.
inline constexpr std::int32_t kStallRefMin_Q16 = 20 << 16;
inline constexpr fx::q31 kStallIqSat_pu = pu::amps_pu(0.95 * board::i_max_A);
inline constexpr std::uint32_t kStallPeriods = pu::kPwmPeriodsPerSecond / 50U;  // 20 ms
inline constexpr unsigned kStallFilterLog2 = 6U;  // the speed's low-pass: tau = 64 periods, 3.2 ms

// Open phase: over a window in which the electrical angle turned by >= 1/3 turn (RUN) or 20 ms
// of alignment (ALIGN, fixed angle along phase a: no phase is at zero there), the mean |i| of one
// phase is below 1/8 of the largest phase mean while the largest is >= 0.15 A. A healthy
// sinusoid over 1/3 turn gives a ratio >= 0.58 (worst phase at its zero crossing), so 1/8 keeps a
// factor 4.6 of margin; 0.15 A is 150 ADC counts (noise is ~1 count). A window without 1/3 turn
// within 0.25 s (near standstill in RUN: a phase may legitimately sit near zero) is dropped.
inline constexpr fx::q31 kOpenPhaseMinMean_pu = pu::amps_pu(0.15);
inline constexpr std::uint32_t kOpenPhaseRatio = 8U;
inline constexpr std::uint32_t kOpenPhaseAlignPeriods = pu::kPwmPeriodsPerSecond / 50U;  // 20 ms
inline constexpr std::uint32_t kOpenPhaseMaxPeriods = pu::kPwmPeriodsPerSecond / 4U;     // 0.25 s
inline constexpr std::int64_t kOpenPhaseTurn = 0x55555555LL;                        // 1/3 turn

// Phase sum (drive/protections.h: why the three low-side currents sum to zero at the sample):
// over the records of ALIGN and RUN whose sample had every low switch on, a CUSUM of
// |i_a + i_b + i_c| - floor, fault above the limit. Floor 0.1 A: above the mean |residual| of the
// noisiest scenario (0.053 A rms per channel, fig. 6: mean 0.073 A), which keeps the sum's drift
// negative; limit 2 A x records: a residual of 0.15 A (an offset step of ~150 counts) trips in
// ~40 periods (2 ms), 0.6 A in 4, and the noise's CUSUM exceeds it with a probability ~e^-36.
// Detail: the residual in ADC counts. Formats: Q3.29 pu (each phase >> 2: the sum cannot overflow).
inline constexpr std::int32_t kPhaseSumFloor = pu::amps_pu(0.1) >> 2;
inline constexpr std::int32_t kPhaseSumLimit = pu::amps_pu(2.0) >> 2;
static_assert(kPhaseSumLimit < (1 << 30), "CUSUM + one residual (< 3 * 2^29) stays below 2^31");

// Overspeed: |speed| (RUN: the control frame's, sensorless the estimate; else the encoder's)
// above the board's overspeed_rpm (drive::kOverspeed_Q16) for 5 ms: longer than the sensorless
// frame speed's excursions at the start of RUN (measured up to ~2 ms); a rotor driven by its
// load gains ~5 % of speed in that time.
inline constexpr std::uint32_t kOverspeedPeriods = pu::kPwmPeriodsPerSecond / 200U;

// Bus channel stuck: a live bus channel moves with its ADC noise (about 1 count rms on a power
// board; the emulator's [measurement] bus_noise_V_rms): one that changed in at least 16 of the
// 256 calibration periods (gates off, the bus steady: noise alone moves it; ~180 with 1 count rms)
// and then holds one value for 200 periods (10 ms) of ALIGN/RUN has stopped converting (a value
// that noise of >= 0.5 count rms holds that long has a probability below 0.6^200). A channel quiet
// in the calibration (no noise: the emulator's default, or a stuck-from-boot channel) leaves the
// check disarmed for that run, unless the parameter bus_live_check is on (a board whose channel
// is known to show its noise): then a quiet calibration refuses the start at ALIGN's first record
// (bus_sensor_stuck). Detail: the stuck reading, counts.
inline constexpr std::uint32_t kBusAliveMoves = 16U;
inline constexpr std::uint32_t kBusStuckPeriods = pu::kPwmPeriodsPerSecond / 100U;  // 10 ms

// Command keep-alive: `keepalive <ms>` (1..60000, 0 = off) while the drive is active.
inline constexpr std::uint32_t kKeepaliveMax_ms = 60000U;

// The main loop's consistent copy of the ISR's latest record (protect_read_sample).
struct RecordCopy {
  drive::PeriodRecord rec;
  DriveState state;            // Shared::state_published of the same period
  std::int32_t omega_enc_Q16;  // the encoder speed estimate (IsrState::omega_hat_Q16_radps), Q15.16 rad/s
};

// ---- main loop ------------------------------------------------------------------------------
// Boot check (init, before the first interrupt, after the boot command batch): verifies the
// gain tables the firmware carries (drive/tables_check.h); FaultCode::table_check (the drive
// refuses to run; the status is the snapshot detail) or none.
FaultCode protect_boot_check(std::int32_t& detail);
// Main-loop step: watchdog kick, new records -> detectors -> posted faults, keep-alive. `s` and
// `seq` get the pass's copy of the latest record (protect_read_sample) for the other detectors
// of the pass (sync_background); false (and `s` unspecified) if the ISR kept writing.
bool protect_background(drive::Drive& d, RecordCopy& s, std::uint32_t& seq);
// Every received command line and valid frame (keep-alive timer).
void protect_note_command();
// MAIN LOOP: a consistent copy of the ISR's latest record (Shared::n_published, its sequence
// number, unchanged across the copy); false if the ISR kept writing during four tries.
bool protect_read_sample(const drive::Drive& d, RecordCopy& out, std::uint32_t& seq);
// MAIN LOOP: posts a fault for the ISR to enter at its next period (gates off first there);
// the first posting wins until the ISR has taken it. Used by the loss-of-synchronism monitor.
void protect_post(drive::Drive& d, FaultCode f, std::int32_t detail);
// Keep-alive time in ms (0 = off; the caller checks <= kKeepaliveMax_ms; restarts the timer):
// command `keepalive`, parameter keepalive_timeout, framed keepalive.
void protect_set_keepalive(std::uint32_t ms);
std::uint32_t protect_keepalive_ms();
// Parameter bus_live_check (see kBusAliveMoves).
void protect_set_bus_live_check(bool on);
bool protect_bus_live_check();
// Protection commands (keepalive, ping); true if `tok[0]` was one (reply sent).
bool protect_command(char* const* tok, int nt);
// Test hook (fault injection): flips a bit of the RAM copy of the gain-table header that the boot
// check verifies; false once the boot check has run. Reached only from the test-command build
// (app/test_commands.cpp), so the target image does not contain it.
bool protect_inject_table_bitflip(std::uint8_t word, std::uint8_t bit);
// `clear`: nullptr if the cause of the latched fault is gone, else the reason (for "err clear: ").
const char* protect_clear_refusal(const drive::Drive& d, FaultCode f);
// The fault report line: "fault <text>; code=<n> detail=<d> snapshot state=<s> n=<n> i_a_mA=..
// i_b_mA=.. i_c_mA=.. v_bus_mV=.. omega_mrad_s=..".
void protect_report_fault(const drive::Drive& d, FaultCode f);
// The report of Shared::later entry k (a fault found while in fault): "fault later <text>;
// code=<n> in_fault=<first code> v_bus_mV=..".
void protect_report_later_fault(const drive::Drive& d, std::uint8_t k);
// Why `run` is refused on this board, or nullptr: a board without a hardware overcurrent path
// (board file protection.hardware_overcurrent = false) unless its file allows running on the
// software checks alone (protection.run_without_hardware_overcurrent = true).
const char* protect_start_refusal(bool hardware_overcurrent, bool run_without_hardware_overcurrent);
// Back to power-on state (init).
void protect_reset();

}  // namespace hinf::app
