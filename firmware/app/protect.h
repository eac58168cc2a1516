// Protections of the firmware application: fault snapshot, the main-loop detectors (stall, open
// phase, command keep-alive), the boot check of the gain table, the watchdog kick, the fault
// report and the conditions under which `clear` is accepted. The per-period threshold checks
// (break, software overcurrent, bus over/under-voltage) stay in the ISR (app.cpp); this header
// gives the ISR three SHORT inline hooks (a few loads/stores, one comparison).
//
// Division of work (firmware/README.md, "Protections", has the table of codes, conditions,
// thresholds and latencies):
//  * ISR, every period (CALLED IN INTERRUPT CONTEXT): the measured currents and bus voltage are
//    stored into the sample (protect_isr_measure) right after conversion; a fault posted by the
//    main loop is taken like any other (protect_isr_pending) and turned into gates-off + fault
//    code by the ISR's enter_fault, which latches the snapshot (protect_isr_latch) AFTER the gates
//    are off and BEFORE the fault code is published. At the end of the period the ISR publishes
//    the reference speed, the q current command and the Park angle (protect_isr_publish), before
//    it publishes the period counter Drive::n_published (release), which serves as the sample's
//    sequence number (it advances every period while the drive is active, which is when the
//    detectors run; it restarts at 0 with `run`).
//  * Main loop (protect_background): reads each new sample (sequence-number protocol: copy, then
//    check the number did not change; the state and the speed estimate are read from Drive in
//    the same copy), runs the slow detectors and posts a fault code for the ISR (req_fault).
//    Gate-off latency of a main-loop fault: detection + at most one period.
//  * The snapshot is the sample of the period in which the ISR entered the fault: for the ISR's
//    own checks, the values that tripped; for a posted fault, the period after the detection.
//
// Concurrency: single core; the ISR preempts the main loop, never the reverse. The ISR writes
// `sample`, `seq`, `snap`; the main loop writes `req_fault` (and `req_detail` before it).
#pragma once

#include <atomic>
#include <cstdint>

#include "app/drive.h"
#include "app/scaling.h"
#include "fixed/angle.h"
#include "fixed/q.h"
#include "foc/transforms.h"

namespace hinf::app {

// ---- thresholds (compile time, from the board file) ----------------------------------------
// Bus hysteresis: a bus fault may be cleared only once the bus is back inside the window by this
// margin (2 V, about 4 % of the 48 V nominal: above the ADC noise and the ripple of a source with
// series resistance, so a bus sitting at a threshold cannot toggle the drive).
inline constexpr double kBusHysteresis_V = 2.0;
inline constexpr std::uint16_t kBusOverClear_counts = bus_counts(board::v_bus_max_V - kBusHysteresis_V);
inline constexpr std::uint16_t kBusUnderClear_counts = bus_counts(board::v_bus_min_V + kBusHysteresis_V);
static_assert(kBusUnderClear_counts < kBusOverClear_counts, "bus window wider than twice the hysteresis");

// Stall: |omega*| >= 20 rad/s, the q current command saturated (>= 95 % of i_max) and the
// measured/estimated speed below a quarter of omega* in the reference's direction (stopped or
// driven backwards), all for 20 ms without a break. 20 ms: the speed loop (150 Hz) saturates
// within a few ms of a lock; a healthy start saturates too but the rotor then follows.
inline constexpr std::int32_t kStallRefMin_Q16 = 20 << 16;
inline constexpr fx::q31 kStallIqSat_pu = amps_pu(0.95 * board::i_max_A);
inline constexpr std::uint32_t kStallPeriods = kPwmPeriodsPerSecond / 50U;  // 20 ms

// Open phase: over a window in which the electrical angle turned by >= 1/3 turn (RUN) or 20 ms
// of alignment (ALIGN, fixed angle along phase a: no phase is at zero there), the mean |i| of one
// phase is below 1/8 of the largest phase mean while the largest is >= 0.15 A. A healthy
// sinusoid over 1/3 turn gives a ratio >= 0.58 (worst phase at its zero crossing), so 1/8 keeps a
// factor 4.6 of margin; 0.15 A is 150 ADC counts (noise is ~1 count). A window without 1/3 turn
// within 0.25 s (near standstill in RUN: a phase may legitimately sit near zero) is dropped.
inline constexpr fx::q31 kOpenPhaseMinMean_pu = amps_pu(0.15);
inline constexpr std::uint32_t kOpenPhaseRatio = 8U;
inline constexpr std::uint32_t kOpenPhaseAlignPeriods = kPwmPeriodsPerSecond / 50U;  // 20 ms
inline constexpr std::uint32_t kOpenPhaseMaxPeriods = kPwmPeriodsPerSecond / 4U;     // 0.25 s
inline constexpr std::int64_t kOpenPhaseTurn = 0x55555555LL;                        // 1/3 turn

// Command keep-alive: `keepalive <ms>` (1..60000, 0 = off) while the drive is active.
inline constexpr std::uint32_t kKeepaliveMax_ms = 60000U;

// ---- shared state ---------------------------------------------------------------------------
struct ProtectSample {
  fx::q31 i_pu[3];            // measured phase currents, Q1.31 pu (after the offset)
  std::uint16_t v_bus_counts; // bus voltage, ADC counts
  std::uint8_t state;         // DriveState at the end of the period
  std::int32_t w_ref_Q16;     // speed reference, Q15.16 rad/s (0 outside RUN)
  fx::q31 iq_cmd_pu;          // q current command (ALIGN: the d command), Q1.31 pu
  fx::angle_q32 theta_q32;    // Park angle of the period
  std::int32_t omega_Q16;     // speed estimate, Q15.16 rad/s (main loop: copied from Drive)
  // RUN only (zero otherwise), for the loss-of-synchronism monitor (app/sync.h):
  foc::DQ i_frame_pu;         // currents in the control frame, Q1.31 pu
  foc::DQ v_prev_pu;          // the limited voltage of the previous period (applied during this one)
  std::int32_t w_frame_Q16;   // control frame speed (electrical), Q15.16 rad/s
};

struct FaultSnapshot {
  fx::q31 i_pu[3];            // phase currents of the period the ISR entered the fault, Q1.31 pu
  std::uint16_t v_bus_counts; // bus voltage, counts
  std::uint8_t state;         // DriveState BEFORE the fault
  std::int32_t omega_Q16;     // speed estimate, Q15.16 rad/s
  std::uint32_t n;            // periods since `run` (the reference time base)
  std::int32_t detail;        // code-specific: phase 0..2 (open phase), table status, ...
};

struct Protect {
  // ISR-written
  ProtectSample sample{};
  FaultSnapshot snap{};
  // main loop -> ISR
  std::atomic<std::uint8_t> req_fault{0U};  // FaultCode to enter at the next period, 0 = none
  std::int32_t req_detail = 0;              // written before req_fault (release)
  std::int32_t isr_detail = 0;              // detail of an ISR-detected fault, set before enter_fault
};
extern Protect g_protect;

// ---- ISR hooks (CALLED IN INTERRUPT CONTEXT; a few loads and stores) ------------------------
// The period's measurements, stored right after conversion (the snapshot's source).
inline void protect_isr_measure(fx::q31 ia, fx::q31 ib, fx::q31 ic, std::uint16_t vb) {
  ProtectSample& s = g_protect.sample;
  s.i_pu[0] = ia;
  s.i_pu[1] = ib;
  s.i_pu[2] = ic;
  s.v_bus_counts = vb;
}
// A fault posted by the main loop (stall, open phase, keep-alive), or FaultCode::none.
inline FaultCode protect_isr_pending() { return static_cast<FaultCode>(g_protect.req_fault.load(std::memory_order_relaxed)); }
// End of the period, BEFORE Drive::n_published is stored (the sequence number): what the
// main-loop detectors need.
inline void protect_isr_publish(std::int32_t w_ref_Q16, fx::q31 iq_cmd_pu, fx::angle_q32 theta_q32, foc::DQ i_frame_pu,
                                foc::DQ v_prev_pu, std::int32_t w_frame_Q16) {
  ProtectSample& s = g_protect.sample;
  s.w_ref_Q16 = w_ref_Q16;
  s.iq_cmd_pu = iq_cmd_pu;
  s.theta_q32 = theta_q32;
  s.i_frame_pu = i_frame_pu;
  s.v_prev_pu = v_prev_pu;
  s.w_frame_Q16 = w_frame_Q16;
}
// Latches the snapshot; called by enter_fault AFTER gates_disable() and BEFORE the fault code is
// published (the main loop reads the code with acquire, then the snapshot). Not on the normal
// path. CALLED IN INTERRUPT CONTEXT (also from init for the boot check).
void protect_isr_latch(const Drive& d, FaultCode f);

// ---- main loop ------------------------------------------------------------------------------
// Boot check (init, before the first interrupt, after the boot command batch): verifies the
// gain table(s) the firmware carries; FaultCode::table_check (drive refuses to run) or none.
FaultCode protect_boot_check();
// Main-loop step: watchdog kick, new samples -> detectors -> posted faults, keep-alive.
void protect_background(Drive& d);
// Every received command line (keep-alive timer).
void protect_note_command();
// MAIN LOOP: a consistent copy of the ISR's latest sample (Drive::n_published, its sequence
// number, unchanged across the copy); false if the ISR kept writing during four tries.
bool protect_read_sample(const Drive& d, ProtectSample& out, std::uint32_t& seq);
// MAIN LOOP: posts a fault for the ISR to enter at its next period (gates off first there);
// the first posting wins until the ISR has taken it. Used by the loss-of-synchronism monitor.
void protect_post(const Drive& d, FaultCode f, std::int32_t detail);
// Protection commands (keepalive, ping, inject); true if `tok[0]` was one (reply sent).
bool protect_command(char* const* tok, int nt);
// `clear`: nullptr if the cause of the latched fault is gone, else the reason (for "err clear: ").
const char* protect_clear_refusal(FaultCode f);
// The fault report line: "fault <text>; code=<n> detail=<d> snapshot state=<s> n=<n> i_a_mA=..
// i_b_mA=.. i_c_mA=.. v_bus_mV=.. omega_mrad_s=..".
void protect_report_fault(FaultCode f);
// Back to power-on state (init).
void protect_reset();

}  // namespace hinf::app
