// The framed command/telemetry front end of the firmware application (frames.cpp), beside the
// ASCII console (commands.cpp) on the same HAL byte stream. Protocol: firmware/proto/README.md.
// Commands go through the shared executor (executor.h), so a framed `start` and an ASCII `run`
// have the same effect.
//
// Telemetry: the ISR latches raw values into a snapshot (telemetry_isr, a few stores, no
// formatting, never blocks) every `decimation` PWM periods; the main loop (frames_background)
// converts the snapshot to the frame's units, encodes and writes the frame. Ownership of the
// snapshot passes by the `snap_ready` flag (single core, the ISR preempts the main loop):
//   ISR:       if !snap_ready: write snap, then snap_ready = true (release); else count an overrun
//   main loop: if snap_ready (acquire): copy snap, then snap_ready = false (release)
// so neither side ever reads a half-written snapshot. A status request asks the ISR for one
// snapshot (snap_request); its reply goes out when that snapshot is taken (normally the next
// period), so the ISR does no work for telemetry while telemetry is off: about 8 instructions
// per period (counter, two loads, compare), the latch (out of line) only when due.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>

#include "drive/record.h"
#include "fixed/angle.h"
#include "fixed/q.h"
#include "proto/proto.h"

namespace hinf::app {

// Raw ISR values (formats of the ISR: currents and voltages Q1.31 pu, speeds Q15.16 rad/s).
struct TelemetrySnapshot {
  std::uint32_t period = 0U;  // ISR calls since init (wraps modulo 2^32)
  fx::q31 i_d_pu = 0, i_q_pu = 0, v_d_pu = 0, v_q_pu = 0;
  std::int32_t w_ref_Q16 = 0, w_hat_Q16 = 0;
  fx::angle_q32 theta_q32 = 0U;
  std::uint16_t v_bus_counts = 0U;
  std::uint8_t state = 0U, fault = 0U;
  std::int32_t r_hat_pu = 0, l_rel_q29 = 0;  // the law's estimates (drive/record.h; 0: none)
  bool for_telemetry = false;  // latched by the telemetry countdown (else by a status request)
};

// Counters of the framed front end (saturating; see also the decoder's RxCounters).
struct FrameCounters {
  std::uint32_t unknown_type = 0U, bad_length = 0U, out_of_range = 0U, bad_state = 0U, plan_failed = 0U;
  std::uint32_t binary_lines = 0U;  // console lines dropped for non-text bytes
  std::uint32_t tx_short = 0U;      // frames the stream accepted only in part (the receiver drops them)
};

inline constexpr std::size_t kMaxPendingStatus = 4U;

// State of the framed front end; a member of App, so init() resets it with the drive.
struct FramesState {
  proto::FrameDecoder decoder;
  FrameCounters counters;
  // telemetry
  std::atomic<std::uint16_t> decimation{0U};  // written by the main loop, read by the ISR; 0 = off
  std::uint16_t countdown = 0U;                // ISR-owned
  std::uint32_t isr_periods = 0U;              // ISR-owned
  std::atomic<std::uint32_t> overruns{0U};     // written by the ISR only (load + store, saturating): due, but
                                               // the main loop had not taken the last one; read by the main loop
  std::atomic<bool> snap_ready{false};
  std::atomic<bool> snap_request{false};       // main loop sets (status request), the ISR clears when it latches
  // Nonzero while telemetry is on or a status request waits: the ISR's one check per period when
  // idle. Bit 0 = telemetry on, bit 1 = status request. The main loop sets/clears bit 0 and sets
  // bit 1; the ISR clears bit 1. The main loop's load-modify-store can at worst re-set a bit the
  // ISR has just cleared (one extra snapshot), never lose one: the ISR runs to completion.
  std::atomic<std::uint8_t> armed{0U};
  TelemetrySnapshot snap;    // ISR writes while !snap_ready; main loop reads while snap_ready
  TelemetrySnapshot latest;  // main loop: last snapshot taken (status replies)
  std::uint8_t telemetry_seq = 0U;
  std::uint8_t fault_events = 0U;  // fault_event frames sent (their seq, mod 256)
  std::uint32_t telemetry_sent = 0U;
  std::uint8_t status_seq[kMaxPendingStatus] = {};  // status requests waiting for the snapshot
  std::uint8_t status_pending = 0U;
};

// What the console does with a received byte (frames_feed decides; proto.h has the rule).
enum class StreamByte : std::uint8_t {
  text,            // console text: the line reader takes it
  frame,           // consumed by the framed front end
  line_discarded,  // a 0x00 began a frame: the console drops its partial line
  text_recovered,  // a partial frame was text (proto.h): the line reader takes frames_recovered(),
                   // then this byte
  binary_tail,     // an overlong non-text frame was dropped: the rest of its line is not text
};
// MAIN LOOP: every received byte, in order, with the time it was read (hal::time_us()).
// Complete frames are executed here and answered.
StreamByte frames_feed(std::uint8_t byte, std::uint32_t now_us);
// MAIN LOOP: the frame timeout while no byte comes (FrameDecoder::expire): text_recovered (the
// line reader takes frames_recovered()), line_discarded (a partial frame was dropped: answered
// "err frame dropped: ...", so a command line swallowed by it does not vanish silently), or frame
// (nothing to do).
StreamByte frames_expire(std::uint32_t now_us);
// MAIN LOOP: the bytes of the last text_recovered (valid until the next frames_feed).
const std::uint8_t* frames_recovered(std::size_t& n);
// MAIN LOOP: the console dropped a line for non-text bytes (counted).
void frames_count_binary_line();
// MAIN LOOP: the fault_event frame, once per latched fault (report_events, after the console's
// fault line; the ISR turned the gates off before it published the code). Sent only once a valid
// frame has been received, so a console-only client never sees binary bytes.
void frames_fault_event();
// MAIN LOOP: the telemetry decimation (0 = off, else >= proto::kMinTelemetryDecimation; the
// caller checks), for set_telemetry and the parameter telemetry_rate.
void frames_set_decimation(std::uint16_t dec);
// MAIN LOOP: sends the telemetry frame when a snapshot is ready and telemetry is on.
void frames_background();

// CALLED IN INTERRUPT CONTEXT, once per PWM period at its end (inline at its one call site in
// app.cpp): counts the period and, when the telemetry countdown (decimation N: every N-th period)
// or a status request makes it due, copies the period's record into the snapshot (stores only).
// Formats: currents and voltages Q1.31 pu, speeds Q15.16 rad/s, angle binary (angle_q32), bus ADC
// counts. The period counter wraps modulo 2^32. Cost on the Cortex-M4 replay: see
// firmware/proto/README.md.
inline void telemetry_isr(FramesState& s, const drive::PeriodRecord& r, std::int32_t w_drive_Q16, std::uint8_t state,
                          const std::atomic<std::uint8_t>& fault) {
  ++s.isr_periods;
  if (s.armed.load(std::memory_order_relaxed) == 0U) return;  // telemetry off, no status request
  const std::uint16_t dec = s.decimation.load(std::memory_order_relaxed);
  bool due = false;
  if (dec != 0U) {
    if (s.countdown == 0U || s.countdown > dec) s.countdown = dec;  // (re)armed after a rate change
    due = --s.countdown == 0U;
    if (due) s.countdown = dec;
  }
  if (!due && !s.snap_request.load(std::memory_order_relaxed)) return;
  if (s.snap_ready.load(std::memory_order_relaxed)) {  // the main loop has not taken the last one
    if (due) {  // load + store (the main loop only reads it): no read-modify-write needed
      const std::uint32_t o = s.overruns.load(std::memory_order_relaxed);
      if (o != 0xFFFFFFFFU) s.overruns.store(o + 1U, std::memory_order_relaxed);
    }
    return;  // (a status request stays pending: served by the next latch)
  }
  if (s.snap_request.load(std::memory_order_relaxed)) {
    s.snap_request.store(false, std::memory_order_relaxed);
    s.armed.store(static_cast<std::uint8_t>(s.armed.load(std::memory_order_relaxed) & 1U), std::memory_order_relaxed);
  }
  TelemetrySnapshot& t = s.snap;
  t.period = s.isr_periods;
  t.i_d_pu = r.control.i_dq_pu.d;
  t.i_q_pu = r.control.i_dq_pu.q;
  t.v_d_pu = r.control.v_dq_pu.d;
  t.v_q_pu = r.control.v_dq_pu.q;
  t.w_ref_Q16 = r.control.w_ref_Q16;
  t.w_hat_Q16 = w_drive_Q16;
  t.theta_q32 = r.control.theta_q32;
  t.v_bus_counts = r.measured.v_bus_counts;
  t.state = state;
  t.fault = fault.load(std::memory_order_relaxed);
  t.r_hat_pu = r.control.r_hat_pu;
  t.l_rel_q29 = r.control.l_rel_q29;
  t.for_telemetry = due;
  s.snap_ready.store(true, std::memory_order_release);
}

}  // namespace hinf::app
