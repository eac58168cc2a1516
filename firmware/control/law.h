// The control-law interface of the RUN state (one PWM period).
//
// Every law (PiLaw, pi_law.h; PaperLaw, paper_law.h; RobustLaw, robust_law.h) is a class with
// these four members, called by the drive's RUN state in this order (drive/law_step.h); the
// drive selects the law with a switch on its design (static dispatch: no virtual call in the ISR):
//
//   fx::angle_q32 park_angle(fx::angle_q32 sensor_q32) const;
//       angle of the law's dq frame at this period's sampling instant (for Park of the measured
//       currents). A sensorless law ignores sensor_q32 (its own estimate, e.g. (30)).
//   LawOutput step(const LawInput& in);
//       the control step: requested dq voltage, the frame angle and speed for the inverse Park.
//   void commit(foc::DQ v_applied_pu, bool limited);
//       the voltage actually applied after the drive's limit (anti-windup; an observer is fed the
//       APPLIED voltage); called after the compare values are written (off the ADC -> compare path).
//   void reset();
//       back to the initial state (entering RUN).
//
// All members are CALLED IN INTERRUPT CONTEXT except reset (ISR or main loop while idle).
// Formats: currents and voltages Q1.31 per unit of the firmware's bases (units/per_unit.h),
// speeds Q15.16 rad/s, angles angle_q32.
#pragma once

#include <cstdint>

#include "control/feedforward.h"
#include "control/reference.h"
#include "fixed/angle.h"
#include "foc/transforms.h"

namespace hinf::ctl {

struct LawInput {
  foc::DQ i_meas_pu;                   // measured currents in the law's frame (Park at park_angle)
  RefSample ref;                       // omega*, omega*', omega*''
  CurrentRef i_ref;                    // i* (21) and di*/dt
  const std::int32_t* gains;           // latest complete scheduled-gain buffer, or nullptr
  fx::q31 v_max_pu;                    // voltage-vector limit of this period
  std::int32_t omega_meas_Q16_radps;   // encoder speed estimate (mechanical; read with angle `true`); robust: 0
  // largest braking q current of this period (drive/regen.h: the bus in the regen band; else
  // kQ31Max). Q1.31 pu. A law that declares kLimitsBraking keeps its own current under it.
  fx::q31 i_brake_max_pu = fx::kQ31Max;
};

struct LawOutput {
  foc::DQ v_pu;                        // requested dq voltage (before the limit)
  fx::angle_q32 theta_q32;             // frame angle at the sampling instant
  std::int32_t omega_e_Q16_radps;      // electrical frame speed (for the computation-delay advance)
  // A law that predicts the mean current of the interval its voltage acts over (frame of the
  // inverse Park) gives it to the dead-time compensation; otherwise the app predicts it.
  bool has_i_dt = false;
  foc::DQ i_dt_pu{0, 0};
  // A law that runs on its own reference speed (a governor's, or 0 while it identifies) names the
  // speed its gains are to be scheduled at (Q15.16 rad/s, mechanical); otherwise omega*.
  bool has_w_sched = false;
  std::int32_t w_sched_Q16_radps = 0;
};

}  // namespace hinf::ctl
