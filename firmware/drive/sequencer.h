// The sequencer stage: the drive's state machine, one function per state,
//   idle -> offset_cal (2^8 periods, gates off) -> align (DC current along theta = 0) -> run -> stop -> idle
// and fault from any state (enter_fault: gates off first). The main loop's requests (start, stop,
// clear) are taken at the start of the period (take_requests); every state change happens here,
// in the ISR. Each state function returns what the modulator is to do this period (the zero
// vector once it has entered a fault). Power: the power-stage port of drive/drive.h.
#pragma once

#include <atomic>
#include <cstdint>

#include "control/feedforward.h"
#include "control/motor_ff.h"
#include "drive/drive.h"
#include "drive/ident.h"
#include "drive/image.h"
#include "drive/law_step.h"
#include "drive/measure.h"
#include "drive/modulator.h"
#include "drive/protections.h"
#include "drive/setpoint.h"
#include "fixed/angle.h"
#include "fixed/q.h"
#include "foc/transforms.h"
#include "motor/motor_config.h"

namespace hinf::drive {

namespace seq_detail {
// Alignment current ramp per period (Q1.31 pu).
constexpr fx::q31 kIdAlign_pu = pu::amps_pu(kAlignCurrent_A);
constexpr fx::q31 kIdAlignStep_pu = kIdAlign_pu / static_cast<fx::q31>(kAlignRampPeriods);
constexpr fx::SinCos kAxis{0, fx::kQ31Max};  // sin/cos of theta = 0

// A request flag of the main loop: load + store, no read-modify-write (the main loop cannot run
// while the ISR does). Single core: the main loop's stores are visible to the ISR in program
// order; a compiler fence gives the acquire ordering without a DMB. CALLED IN INTERRUPT CONTEXT.
[[gnu::always_inline]] inline bool take(std::atomic<bool>& flag) {
  if (!flag.load(std::memory_order_relaxed)) return false;
  std::atomic_signal_fence(std::memory_order_acquire);
  flag.store(false, std::memory_order_relaxed);
  return true;
}
}  // namespace seq_detail

// Latches the fault snapshot (drive/record.h) from this period's measurements, the state before
// the fault, the speed the drive ran on and the detail (posted with the fault by the main loop,
// or IsrState::fault_detail), and consumes both. Not on the normal path.
// CALLED IN INTERRUPT CONTEXT (and from init).
void latch_fault_snapshot(Drive& d, FaultCode f);

// Every state change except to fault. Entering a state without control (idle, offset_cal, stop)
// clears the record's control and sync parts, so probes, telemetry and the main loop's detectors
// read zero there (ALIGN and RUN write them every period). CALLED IN INTERRUPT CONTEXT.
[[gnu::always_inline]] inline void enter(Drive& d, DriveState s) {
  d.isr.state = s;
  d.isr.k_state = 0U;
  if (s != DriveState::align && s != DriveState::run) {
    d.record.control = PeriodRecord::Control{};
    d.record.sync = PeriodRecord::Sync{};
  }
  d.shared.state_published.store(static_cast<std::uint8_t>(s), std::memory_order_release);
}

// Gates off FIRST, then the snapshot (after the gates are off, before the code is published),
// then the state and the fault code. CALLED IN INTERRUPT CONTEXT (and from init).
template <class Power>
void enter_fault(Drive& d, FaultCode f, Power& pw) {
  pw.gates_off();
  latch_fault_snapshot(d, f);
  d.isr.state = DriveState::fault;
  d.isr.k_state = 0U;
  d.record.control = PeriodRecord::Control{};
  d.record.sync = PeriodRecord::Sync{};
  d.shared.fault.store(static_cast<std::uint8_t>(f), std::memory_order_release);
  d.shared.state_published.store(static_cast<std::uint8_t>(DriveState::fault), std::memory_order_release);
}

// A fault the ISR's checks found while in fault: appended to Shared::later (each code once, in
// order, with the period's bus voltage) unless it is the latched one or the list is full.
// CALLED IN INTERRUPT CONTEXT (the fault state only).
void note_later_fault(Drive& d, FaultCode f, std::uint16_t v_bus_counts);

// In fault: every check of isr_check that still means something with the gates off (the break
// latch, overcurrent, bus overvoltage, overspeed on the encoder), each noted on its own (the
// first-match order of isr_check would let the latched condition hide the others).
// CALLED IN INTERRUPT CONTEXT (the fault state only: off the normal path).
template <class Power>
[[gnu::noinline, gnu::cold]] void check_in_fault(Drive& d, const Sample& s, Power& pw) {
  constexpr fx::q31 kI = kSwOvercurrent_pu;
  const std::uint16_t v = s.v_bus_counts;
  if (pw.break_latched()) note_later_fault(d, FaultCode::break_input, v);
  if (s.i_a_pu > kI || s.i_a_pu < -kI || s.i_b_pu > kI || s.i_b_pu < -kI || s.i_c_pu > kI || s.i_c_pu < -kI) {
    note_later_fault(d, FaultCode::overcurrent, v);
  }
  if (v > kBusOver_counts) note_later_fault(d, FaultCode::bus_overvoltage, v);
  const std::int32_t w = d.isr.omega_drive_Q16_radps;
  if (w > kOverspeed_Q16 || w < -kOverspeed_Q16) note_later_fault(d, FaultCode::overspeed, v);
}

// The ISR's protections (drive/protections.h) in every state; in fault a new condition is only
// noted (the gates are off already). CALLED IN INTERRUPT CONTEXT.
template <class Power>
[[gnu::always_inline]] inline void protect(Drive& d, const Sample& s, Power& pw) {
  if (d.isr.state == DriveState::fault) return check_in_fault(d, s, pw);
  const FaultCode f = isr_check(s, pw, d.isr.state, d.shared);
  if (f != FaultCode::none) enter_fault(d, f, pw);
}

// The main loop's requests: stop (gates off at once), clear (only in fault; re-arms the break
// latch), start (only in idle; refused with a bus undervoltage fault below v_bus_min).
// CALLED IN INTERRUPT CONTEXT.
template <class Power>
[[gnu::always_inline]] inline void take_requests(Drive& d, const Sample& s, Power& pw) {
  IsrState& st = d.isr;
  Shared& sh = d.shared;
  if (seq_detail::take(sh.req_stop) && st.state != DriveState::fault && st.state != DriveState::idle) {
    pw.gates_off();
    enter(d, DriveState::stop);
  }
  if (seq_detail::take(sh.req_clear) && st.state == DriveState::fault) {
    pw.gates_off();  // the active short ends
    pw.break_clear();
    sh.n_later.store(0U, std::memory_order_relaxed);
    sh.fault.store(0U, std::memory_order_release);
    enter(d, DriveState::idle);
  }
  const bool ident = seq_detail::take(d.ident.req_start);
  if ((seq_detail::take(sh.req_start) || ident) && st.state == DriveState::idle) {
    d.ident.isr.after_cal = ident;
    if (s.v_bus_counts < kBusUnder_counts) {
      enter_fault(d, FaultCode::bus_undervoltage, pw);
    } else {
      st.n = 0U;
      st.off_sum[0] = st.off_sum[1] = st.off_sum[2] = 0U;
      st.cursor = ctl::RefCursor{};
      sh.ref_active.store(sh.ref_pending.load(std::memory_order_acquire), std::memory_order_release);
      st.profile = slot_profile(d.cfg, sh.ref_active.load(std::memory_order_relaxed));
      enter(d, DriveState::offset_cal);
    }
  }
}

// ---- one function per state (CALLED IN INTERRUPT CONTEXT) ----------------------------------

// stop: gates off (since the request), the currents decay; idle after kStopPeriods.
[[gnu::always_inline]] inline Actuation state_stop(Drive& d) {
  if (++d.isr.k_state >= kStopPeriods) enter(d, DriveState::idle);
  return kZeroVoltage;
}

// offset_cal: sums 2^kOffsetLog2Periods raw samples per channel with the gates off; the mean
// (sum / 2^8 counts; in pu: sum << (shift - 8), exact) becomes the offset when every channel is
// within kOffsetTolerance_counts of the nominal zero, then the gates go on and align starts.
template <class Power>
[[gnu::always_inline]] inline Actuation state_offset_cal(Drive& d, const Sample& s, Power& pw) {
  IsrState& st = d.isr;
  st.off_sum[0] += s.i_counts[0];
  st.off_sum[1] += s.i_counts[1];
  st.off_sum[2] += s.i_counts[2];
  if (++st.k_state >= (1U << kOffsetLog2Periods)) {
    constexpr std::int64_t nominal_sum = static_cast<std::int64_t>(board::current_zero_counts * (1U << kOffsetLog2Periods) + 0.5);
    constexpr std::int64_t tol_sum = std::int64_t{kOffsetTolerance_counts} << kOffsetLog2Periods;
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      const std::int64_t dev = std::int64_t{st.off_sum[k]} - nominal_sum;
      if (ok && (dev > tol_sum || dev < -tol_sum)) {
        st.fault_detail = static_cast<std::int32_t>(dev >> kOffsetLog2Periods);  // snapshot detail, counts
      }
      ok = ok && dev <= tol_sum && dev >= -tol_sum;
      st.offset_pu[k] = static_cast<fx::q31>(st.off_sum[k] << (pu::kAdcToQ31Shift - kOffsetLog2Periods));
    }
    if (!ok) {
      enter_fault(d, FaultCode::offset_out_of_range, pw);
    } else if (!pw.gates_on()) {
      enter_fault(d, FaultCode::gates_refused, pw);
    } else if (d.ident.isr.after_cal) {
      // zero voltage until the main loop's first command (an older one is not replayed)
      IdentIsr& w = d.ident.isr;
      w = IdentIsr{};
      w.seq = d.ident.cmd_seq.load(std::memory_order_relaxed);
      enter(d, DriveState::ident);
    } else {
      st.id_align_pu = 0;
      st.align_extra = 0U;
      d.laws.pi.reset();
      d.shared.omega_ref_published_Q16.store(0, std::memory_order_relaxed);
      d.shared.i_ref_published_pu.store(0, std::memory_order_relaxed);
      enter(d, DriveState::align);
    }
  }
  return kZeroVoltage;
}

// align: DC current along theta = 0 through the PI current loops, ramped to kAlignCurrent_A in
// kAlignRampPeriods and held until the rotor has settled (kAlignEndPeriod, drive/state.h), then the
// laws reset and RUN starts.
[[gnu::always_inline]] inline Actuation state_align(Drive& d, const Sample& s) {
  using seq_detail::kAxis;
  IsrState& st = d.isr;
  st.id_align_pu = st.id_align_pu + seq_detail::kIdAlignStep_pu < seq_detail::kIdAlign_pu
                       ? st.id_align_pu + seq_detail::kIdAlignStep_pu
                       : seq_detail::kIdAlign_pu;
  const foc::DQ i_dq = foc::park(foc::clarke3(s.i_a_pu, s.i_b_pu, s.i_c_pu), kAxis);
  const foc::DQ v_ff{ctl::apply(st.id_align_pu, ctl::kMotorFeedforward.v_per_i), 0};
  const foc::DQ v_req = d.laws.pi.current_step(foc::DQ{st.id_align_pu, 0}, i_dq, v_ff);
  const foc::VoltageLimitOut lim = foc::limit_voltage(v_req, fx::mul_q31(s.v_bus_pu, kVmaxPerBus));
  d.laws.pi.current_commit(lim.limited);
  const foc::DQ i_dt = ctl::predict_current<kDtMotor>(i_dq, st.v_applied, lim.v, 0);
  st.v_applied = lim.v;
  d.record.control = PeriodRecord::Control{0U, 0, 0, i_dq, lim.v, st.id_align_pu, st.omega_hat_Q16_radps, lim.limited, 0, 0};
  if (st.n + 1U >= kRunStartPeriod) {
    if (kRunStartPeriod + st.align_extra >= kAlignEndPeriod) {
      reset_laws(d.laws, d.cfg.design, d.cfg.angle);
      st.v_applied = foc::DQ{0, 0};
      st.regen_x = 0;
      enter(d, DriveState::run);
    } else {
      ++st.align_extra;
      --st.n;  // the reference's time base waits with the rotor (finish() counts this period again)
    }
  }
  return Actuation{false, lim.v, kAxis, i_dt, DtComp::predictor};
}

// run: the reference of the period (switching to a published plan once its first period has
// come), i* (21), the scheduling variables for the main loop, then the design's law (law_step.h:
// it fills the record; the law's commit follows the compare write, drive/step.h finish).
[[gnu::always_inline]] inline Actuation state_run(Drive& d, const Sample& s) {
  IsrState& st = d.isr;
  Shared& sh = d.shared;
  // (single core: a compiler fence orders the load as an acquire, no DMB; see seq_detail::take)
  const std::uint8_t pend = sh.ref_pending.load(std::memory_order_relaxed);
  std::atomic_signal_fence(std::memory_order_acquire);
  std::uint8_t act = sh.ref_active.load(std::memory_order_relaxed);
  if (pend != act && st.n >= slot_profile(d.cfg, pend).seg[0].n_start) {
    act = pend;
    sh.ref_active.store(act, std::memory_order_release);
    st.cursor = ctl::RefCursor{};
    st.profile = slot_profile(d.cfg, act);
  }
  // the law's input: the reference, i* (21), the gains; the law stage adds currents and limit.
  // The reference as the main loop computed it ahead for this call when it did (setpoint.h
  // ref_ahead: the same values), else here.
  ctl::LawInput in;
  const Shared::RefAhead& ah = sh.ref_ahead;
  const std::uint32_t tag = ah.tag.load(std::memory_order_relaxed);
  std::atomic_signal_fence(std::memory_order_acquire);
  if (tag == sh.isr_calls.load(std::memory_order_relaxed) && ah.n == st.n && ah.slot == act) {
    in.ref = ah.ref;
    in.i_ref = ah.i_ref;
    st.cursor.index = ah.cursor;
  } else {
    in.ref = ctl::ref_eval(st.profile, st.n, st.cursor);
    scale(d.cfg, act, in.ref);
    in.i_ref = ctl::current_reference(in.ref, ctl::kMotorFeedforward);
  }
  in.omega_meas_Q16_radps = st.omega_hat_Q16_radps;
  sh.omega_ref_published_Q16.store(in.ref.omega_Q16_radps, std::memory_order_relaxed);
  sh.i_ref_published_pu.store(in.i_ref.i_ref_pu, std::memory_order_relaxed);
  // (a design the image does not carry (drive/image.h) is never selected: `design` refuses it)
  switch (d.cfg.design) {
    case Design::paper:
    case Design::paper_without_hinf:
      if constexpr (image::kPaper) {
        in.gains = d.gains.paper.latest();
        return law_step<PaperLaw, false>(d.laws.paper, in, s, d);
      }
      break;
    case Design::robust:
      if constexpr (image::kRobust) {
        in.gains = d.gains.robust.latest();
        in.omega_meas_Q16_radps = 0;  // sensorless
        return law_step_body<ctl::RobustLaw, true, true>(d.laws.robust, in, s, d);
      }
      break;
    case Design::robust_adapt:
      if constexpr (image::kRobustAdapt) {
        in.gains = d.gains.adapt.latest();
        in.omega_meas_Q16_radps = 0;  // sensorless
        return adapt_stage(d, in, s);
      }
      break;
    case Design::pi:
    default:
      if constexpr (image::kPi) {
        in.gains = nullptr;
        return law_step<ctl::PiLaw, true>(d.laws.pi, in, s, d);
      }
      break;
  }
  return kZeroVoltage;
}

// A fault whose cause is not a current (bus, speed, detectors): the active short may be applied.
// A current fault (overcurrent, the break, the phase sum: perhaps a phase shorted) keeps every
// switch off: closing the low switches could feed the short.
constexpr bool active_short_allowed(FaultCode f) {
  return f != FaultCode::overcurrent && f != FaultCode::break_input && f != FaultCode::phase_sum && f != FaultCode::gates_refused;
}

// fault: gates off since enter_fault; with Config::active_short and a fault that allows it, from
// the next period on the three low switches closed (compare 0, gates on; the power stage refuses
// once the break has latched: then all off). The motor then brakes on its own short-circuit
// current instead of rectifying into the bus. Not on the normal path.
template <class Power>
[[gnu::always_inline]] inline Actuation state_fault(Drive& d, Power& pw) {
  if (!d.cfg.active_short) return kZeroVoltage;
  if (d.isr.k_state == 0U) {  // the period of the fault: gates off
    d.isr.k_state = 1U;
    return kZeroVoltage;
  }
  const Shared& sh = d.shared;
  bool ok = active_short_allowed(static_cast<FaultCode>(sh.fault.load(std::memory_order_relaxed)));
  // an overcurrent or the break while shorting (noted by check_in_fault this period) ends it
  for (std::uint8_t k = 0U; ok && k < sh.n_later.load(std::memory_order_relaxed); ++k) ok = active_short_allowed(static_cast<FaultCode>(sh.later[k]));
  if (!ok || !pw.gates_on()) {
    pw.gates_off();
    return kZeroVoltage;
  }
  return kActiveShort;
}

// The state of the period. CALLED IN INTERRUPT CONTEXT.
template <class Power>
[[gnu::always_inline]] inline Actuation sequence(Drive& d, const Sample& s, Power& pw) {
  switch (d.isr.state) {
    case DriveState::idle: return kZeroVoltage;
    case DriveState::offset_cal: return state_offset_cal(d, s, pw);
    case DriveState::align: return state_align(d, s);
    case DriveState::run: return state_run(d, s);
    case DriveState::stop: return state_stop(d);
    case DriveState::fault: return state_fault(d, pw);
    case DriveState::ident: return state_ident(d, s);
  }
  return kZeroVoltage;
}

}  // namespace hinf::drive
