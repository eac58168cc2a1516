// One record per PWM period: the signals of the period, filled once by the pipeline's stages and
// read by every consumer: the probes and the framed telemetry (app/app.cpp, app/frames.h), the
// main loop's protections and loss-of-synchronism monitor (app/protect.cpp, app/sync.cpp, under
// the sequence number Shared::n_published), the fault snapshot (enter_fault).
//
// Who writes what (drive/step.h): `measured` every period (measure stage); `control` every period
// by the ALIGN and RUN states and cleared when any other state is entered (so it reads zero in
// idle, offset_cal, stop and fault); `sync` by RUN only, cleared likewise (ALIGN leaves it zero).
// Formats: currents and voltages Q1.31 per unit (units/per_unit.h), speeds Q15.16 rad/s.
#pragma once

#include <cstdint>

#include "fixed/angle.h"
#include "fixed/q.h"
#include "foc/transforms.h"

namespace hinf::drive {

struct PeriodRecord {
  struct Measured {
    fx::q31 i_pu[3];            // phase currents after the offset
    std::uint16_t v_bus_counts; // bus voltage, ADC counts
    bool low_sides_on;          // every low switch conducted at this sample: the phases sum to zero (app/protect.h)
  };
  struct Control {
    fx::angle_q32 theta_q32;    // Park angle (ALIGN: 0)
    std::int32_t w_ref_Q16;     // speed reference, mechanical (ALIGN: 0)
    fx::q31 i_ref_pu;           // i* (21) (ALIGN: 0)
    foc::DQ i_dq_pu;            // measured currents in the control frame
    foc::DQ v_dq_pu;            // the limited voltage request (it acts from the next period)
    fx::q31 i_cmd_pu;           // q current command (pi), i* (paper, robust); ALIGN: the d command
    std::int32_t w_hat_Q16;     // speed of the control frame, mechanical: encoder or estimate
    bool limited;               // the voltage request was limited
    // the law's parameter estimates (robust_adapt; 0 for the other designs): R_hat, Q1.31 of
    // V_base / I_base; L_hat / L_motor, Q3.29
    std::int32_t r_hat_pu;
    std::int32_t l_rel_q29;
  };
  struct Sync {                 // the loss-of-synchronism monitor's inputs (app/sync.h)
    foc::DQ i_frame_pu;         // currents in the control frame
    foc::DQ v_prev_pu;          // the limited voltage of the previous period (applied during this one)
    std::int32_t w_frame_Q16;   // control frame speed, electrical
  };
  Measured measured{};
  Control control{};
  Sync sync{};
};

// Latched by enter_fault after the gates are off and before the fault code is published.
struct FaultSnapshot {
  fx::q31 i_pu[3] = {0, 0, 0};      // phase currents of the period the ISR entered the fault, Q1.31 pu
  std::uint16_t v_bus_counts = 0U;  // bus voltage, counts
  std::uint8_t state = 0U;          // DriveState BEFORE the fault
  std::int32_t omega_Q16 = 0;       // the speed the drive ran on (IsrState::omega_drive_Q16_radps), Q15.16 rad/s
  std::uint32_t n = 0U;             // periods since `run` (the reference time base)
  std::int32_t detail = 0;          // code-specific: phase 0..2 (open phase), table status, ...
  std::uint8_t code = 0U;           // the FaultCode this snapshot belongs to (0: no fault since init)
};

}  // namespace hinf::drive
