// The law stage of RUN: one PWM period of any law of control/law.h (static dispatch: the RUN
// state's switch picks Law) on the period's Sample: Park at the law's angle, the law's step with
// the latest scheduled gains, the voltage limit, the frame the compare values will act in
// (advanced for the computation delay), the period's record. The law's state update (commit)
// runs after the compare values are written (drive/step.h finish).
#pragma once

#include <cstdint>

#include "board/board_config.h"
#include "control/feedforward.h"
#include "control/law.h"
#include "control/motor_ff.h"
#include "drive/drive.h"
#include "drive/measure.h"
#include "drive/modulator.h"
#include "drive/regen.h"
#include "fixed/angle.h"
#include "fixed/q.h"
#include "foc/transforms.h"
#include "motor/motor_config.h"
#include "units/per_unit.h"

namespace hinf::drive {

namespace law_detail {
constexpr double kTwoPi = 6.283185307179586476925286766559;
// Computation-delay advance of the inverse Park, in periods from the sample to the middle of the
// interval the compare values act on: update at the peak (board timer.update_event): they act
// from the next sample to the one after, 1.5 Ts; at the valley: from 0.5 to 1.5 Ts, 1.0 Ts.
constexpr double kAdvancePeriods = board::pwm_update_at_peak ? 1.5 : 1.0;
// Q16 rad/s (electrical) -> angle_q32.
constexpr ctl::CoefBuild kAdvanceB = ctl::make_coef(kAdvancePeriods / board::f_pwm_Hz * 4294967296.0 / kTwoPi / 65536.0);
static_assert(kAdvanceB.ok, "advance coefficient fits");
constexpr ctl::Coef kAdvance = kAdvanceB.c;

// Law::kStepKeepsParkFrame (when declared): step's theta_q32 always equals park_angle's.
template <class Law>
constexpr auto keeps_park_frame(int) -> decltype(Law::kStepKeepsParkFrame) { return Law::kStepKeepsParkFrame; }
// Law::kLimitsBraking (when declared): the law holds LawInput::i_brake_max_pu in its own current
// limit, so the drive's voltage-level regen loop stays out (an observer law's current feedback
// would fight it: drive/regen.h).
template <class Law>
constexpr auto limits_braking(int) -> decltype(Law::kLimitsBraking) { return Law::kLimitsBraking; }
template <class Law>
constexpr bool limits_braking(long) { return false; }
template <class Law>
constexpr bool keeps_park_frame(long) { return false; }
}  // namespace law_detail

// Voltage limit: 0.57 v_bus (0.987 of the linear SVPWM range v_bus / sqrt(3)).
inline constexpr fx::q31 kVmaxPerBus = fx::q31_from_double(0.57);

// The current predictor of the dead-time compensation (control/feedforward.h predict_current)
// for the compiled-in motor (pi, robust, alignment): the sampled current is 1.5 periods late
// for the interval the compare values act in. The paper design runs on its own 359 mH motor,
// whose current moves by at most ~2 mA in those 1.5 periods (Ts V / L at 12 V): it uses the
// sampled current (no predictor: code and ISR time).
inline constexpr ctl::CurrentPredictor kDtMotor =
    ctl::make_current_predictor(ctl::kMotorParams, static_cast<double>(pu::kPwmPeriodsPerSecond));
static_assert(kDtMotor.ok, "current predictor coefficients fit");

// One RUN period (see top). in: the law's input with the reference (ref, i_ref), the gains and
// the measured speed filled in; this stage adds the frame currents and the voltage limit and
// fills the record's control and sync parts (finish, drive/step.h, completes them). The dead-time
// compensation assumes the law's own predicted current when it gives one (LawOutput::has_i_dt),
// else with kPredict kDtMotor's predicted current (kInlinePredictor: its code inlined), else the
// sample. Returns the
// modulator's request. Formats of control/law.h. CALLED IN INTERRUPT CONTEXT.
template <class Law, bool kPredict, bool kInlinePredictor = false>
[[gnu::always_inline]] inline Actuation law_step_body(Law& law, ctl::LawInput& in, const Sample& s, Drive& d) {
  IsrState& st = d.isr;
  const fx::angle_q32 th = law.park_angle(s.sensor_q32);
  const fx::SinCos sc_park = fx::sincos(th);
  in.i_meas_pu = foc::park(foc::clarke3(s.i_a_pu, s.i_b_pu, s.i_c_pu), sc_park);
  in.v_max_pu = fx::mul_q31(s.v_bus_pu, kVmaxPerBus);
  bool regen = false;
  if constexpr (law_detail::limits_braking<Law>(0)) {
    // the regenerative current limit (drive/regen.h) inside the law's own current limit
    if (s.v_bus_counts > kRegenStart_counts) in.i_brake_max_pu = regen_brake_limit(s.v_bus_counts);
  }
  ctl::LawOutput out = law.step(in);
  if constexpr (!law_detail::limits_braking<Law>(0)) {
    // the regenerative current limit (drive/regen.h) before the voltage limit: `limited` for the law
    regen = regen_active(s.v_bus_counts, st.regen_x) &&
            regen_limit(st.regen_x, s.v_bus_counts, in.i_meas_pu.q, out.omega_e_Q16_radps, out.v_pu);
  }
  const foc::VoltageLimitOut lim = foc::limit_voltage(out.v_pu, in.v_max_pu);
  // The compare values apply from the next update event: the frame is advanced by
  // kAdvancePeriods of the frame speed, plus the law's own frame correction (zero for a law whose
  // step keeps the Park frame, Law::kStepKeepsParkFrame). That is a small rotation of the Park
  // frame: rotate_small (a third of a sincos) up to its bound (1/256 turn, 1.4 deg), else sincos.
  std::int64_t adv = ctl::apply(out.omega_e_Q16_radps, law_detail::kAdvance);
  if constexpr (!law_detail::keeps_park_frame<Law>(0)) adv += fx::angle_diff(out.theta_q32, th);
  const bool small = adv <= fx::kRotateSmallMax && adv >= -fx::kRotateSmallMax;
  const fx::SinCos frame = small ? fx::rotate_small(sc_park, static_cast<std::int32_t>(adv))
                                 : fx::sincos(th + static_cast<std::uint32_t>(static_cast<std::uint64_t>(adv)));  // wraps
  foc::DQ i_dt = in.i_meas_pu;
  DtComp dtc = kPredict ? DtComp::predictor : DtComp::paper;
  if (out.has_i_dt) {
    i_dt = out.i_dt_pu;
    dtc = DtComp::law;
  } else if constexpr (kPredict) {
    i_dt = kInlinePredictor ? ctl::predict_current_inline<kDtMotor>(in.i_meas_pu, st.v_applied, lim.v, in.ref.omega_Q16_radps)
                            : ctl::predict_current<kDtMotor>(in.i_meas_pu, st.v_applied, lim.v, in.ref.omega_Q16_radps);
  }
  // the gains' scheduling speed: the law's own when it names one (drive/laws.h schedule_gains)
  if (out.has_w_sched) d.shared.omega_ref_published_Q16.store(out.w_sched_Q16_radps, std::memory_order_relaxed);
  // the period's record (finish, drive/step.h, completes it after the compare write)
  PeriodRecord::Control& c = d.record.control;
  c.theta_q32 = th;
  c.w_ref_Q16 = in.ref.omega_Q16_radps;
  c.i_ref_pu = in.i_ref.i_ref_pu;
  c.i_dq_pu = in.i_meas_pu;
  c.v_dq_pu = lim.v;
  c.limited = lim.limited || regen;
  d.record.sync.w_frame_Q16 = out.omega_e_Q16_radps;
  st.law_stepped = true;
  return Actuation{false, lim.v, frame, i_dt, dtc};
}

// The same, out of line: the pi and paper laws' code runs from flash (the ART accelerator) and
// the ISR body from CCM SRAM (hal/stm32g4/stm32g431xb.ld). The robust design calls the body
// inlined into the ISR: its step and commit are out-of-line functions of robust_law.cpp anyway
// and the call and its arguments cost it ~40 instructions (isr_icount), the design with the least
// margin. (The Sample by value: copied for this call only, so the inlined robust path keeps it
// in registers.) CALLED IN INTERRUPT CONTEXT.
template <class Law, bool kPredict>
[[gnu::noinline]] Actuation law_step(Law& law, ctl::LawInput& in, Sample s, Drive& d) {
  return law_step_body<Law, kPredict>(law, in, s, d);
}

// The robust_adapt design's RUN stage, out of line (drive/adapt_stage.cpp; referenced only in an
// image that carries the design, drive/image.h). CALLED IN INTERRUPT CONTEXT.
Actuation adapt_stage(Drive& d, ctl::LawInput& in, const Sample& s);

}  // namespace hinf::drive
