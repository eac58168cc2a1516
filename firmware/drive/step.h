// One PWM period of the drive, hardware-free: the HAL glue (app/app.cpp isr_adc_eoc) reads the
// inputs, calls step, writes the compare values step returns, then calls finish.
//
//   step:   measure (measure.h) -> protections (protections.h, sequencer.h protect) -> the main
//           loop's requests and the state's function, the law in RUN (sequencer.h, law_step.h)
//           -> modulator (modulator.h)
//   finish: after the compare write (off the ADC -> compare path): the low switches' check of
//           the values written, the RUN law's state update and the rest of RUN's record, the period count, the record published to the main
//           loop (Shared::n_published)
//
// Timing budget (Cortex-M4, instructions per period, measured on the recorded replay by
// `cmake --build --preset cm4 --target isr_icount`): firmware/README.md "ISR budget".
#pragma once

#include <atomic>
#include <cstdint>

#include "drive/drive.h"
#include "drive/image.h"
#include "drive/law_step.h"
#include "drive/measure.h"
#include "drive/modulator.h"
#include "drive/sequencer.h"
#include "foc/transforms.h"
#include "motor/motor_config.h"

namespace hinf::drive {

// CALLED IN INTERRUPT CONTEXT.
template <class Power>
[[gnu::always_inline]] inline foc::Compare3 step(Drive& d, const Inputs& in, Power& pw) {
  const Sample s = measure(d.isr, d.cfg, in, d.record.measured);
  protect(d, s, pw);
  take_requests(d, s, pw);
  const Actuation a = sequence(d, s, pw);
  return modulate(a, s, d.cfg, in.arr_ticks);
}

// After the compare values `written` (step's, for the period of arr_ticks) are written. CALLED IN
// INTERRUPT CONTEXT.
[[gnu::always_inline]] inline void finish(Drive& d, const foc::Compare3& written, std::uint16_t arr_ticks) {
  IsrState& st = d.isr;
  // the phase-sum check's validity (drive/protections.h): these compare values leave every low
  // switch on at their sample (read by the next period's measure: off the ADC -> compare path)
  const std::uint16_t a = written.a, b = written.b, c_max = a > b ? (a > written.c ? a : written.c) : (b > written.c ? b : written.c);
  st.low_sides_ok = static_cast<std::uint8_t>(((static_cast<std::uint32_t>(st.low_sides_ok) << 1U) | (c_max + kLowSideMargin_ticks < arr_ticks ? 1U : 0U)) & 3U);
  if (st.law_stepped) {
    // the law's state update with the applied (limited) voltage, and the rest of RUN's record:
    // the q current command (pi: the speed loop's output, else i*), the frame's currents and the
    // voltage applied during this period (the previous request) for the sync monitor, the frame
    // speed in mechanical units; the request acts during the next period
    st.law_stepped = false;
    PeriodRecord::Control& c = d.record.control;
    PeriodRecord::Sync& y = d.record.sync;
    c.i_cmd_pu = c.i_ref_pu;
    // (only the designs the image carries, drive/image.h)
    switch (d.cfg.design) {
      case Design::paper:
      case Design::paper_without_hinf:
        if constexpr (image::kPaper) d.laws.paper.commit(c.v_dq_pu, c.limited);
        break;
      case Design::robust:
        if constexpr (image::kRobust) d.laws.robust.commit(c.v_dq_pu, c.limited);
        break;
      case Design::robust_adapt:
        if constexpr (image::kRobustAdapt) {
          d.laws.adapt.commit(c.v_dq_pu, c.limited);
          c.r_hat_pu = d.laws.adapt.r_hat_pu();
          c.l_rel_q29 = d.laws.adapt.l_rel_q29();
        }
        break;
      case Design::pi:
      default:
        if constexpr (image::kPi) {
          d.laws.pi.commit(c.v_dq_pu, c.limited);
          c.i_cmd_pu = d.laws.pi.iq_cmd_pu();
        }
        break;
    }
    y.i_frame_pu = c.i_dq_pu;
    y.v_prev_pu = st.v_applied;
    st.v_applied = c.v_dq_pu;
    c.w_hat_Q16 = d.cfg.angle == AngleSource::sensor ? st.omega_hat_Q16_radps
                                                      : y.w_frame_Q16 / static_cast<std::int32_t>(motor::pole_pairs);
  }
  if (st.state != DriveState::idle && st.state != DriveState::fault && st.n != 0xFFFFFFFFU) ++st.n;
  st.omega_drive_Q16_radps = st.state == DriveState::run ? d.record.control.w_hat_Q16 : st.omega_hat_Q16_radps;
  // the record is complete: its sequence number last (the main loop copies, then re-checks it)
  std::atomic_signal_fence(std::memory_order_release);
  d.shared.n_published.store(st.n, std::memory_order_relaxed);
  d.shared.isr_calls.store(d.shared.isr_calls.load(std::memory_order_relaxed) + 1U, std::memory_order_relaxed);
}

}  // namespace hinf::drive
