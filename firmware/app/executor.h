// The command executor shared by the two front ends on the byte stream: the ASCII console
// (commands.cpp) and the framed protocol (frames.cpp). Each front end parses and formats its
// own way; the effect on the drive (requests to the ISR, configuration, the reference plan
// double buffer: see drive/state.h) is made here, once. MAIN LOOP only (never interrupt context).
#pragma once

#include <cstdint>

#include "app/app_state.h"
#include "control/reference.h"

namespace hinf::app {

enum class ExecStatus : std::uint8_t {
  ok = 0U,
  bad_state = 1U,    // not allowed in the drive's current state
  plan_failed = 2U,  // the jerk-limited move cannot be planned (limits or range)
};

// Configuration is accepted only while the drive is idle or in fault (drive/state.h).
bool configurable(const App& a);
DriveState published_state(const App& a);

// `run`: from idle only. Arms the selected reference (plans the constant ramp from 0 when a
// constant reference is selected) and posts the start request.
ExecStatus exec_start(App& a);
// `stop` / `clear`: post the request; the ISR acts on it at its next period (always ok).
void exec_stop(App& a);
// Requests `clear`; returns why it is refused (the cause is still present), or nullptr.
const char* exec_clear(App& a);
// `speed`: while running, a jerk-limited move from the current reference (through the plan
// double buffer, handed over at once or by service_speed_command); while idle or in fault, the
// constant reference for the next start; otherwise bad_state. w_Q16: Q15.16 rad/s.
ExecStatus exec_speed(App& a, std::int32_t w_Q16);
// `ref zero`, `ref paper31 <unit> <scale>` (scale Q8.24, rpm: true for the rpm reading),
// `ref constant <w>` (Q15.16 rad/s). Only while configurable (bad_state otherwise).
ExecStatus exec_ref_zero(App& a);
ExecStatus exec_ref_paper31(App& a, bool rpm, std::int32_t scale_Q24);
ExecStatus exec_ref_constant(App& a, std::int32_t w_Q16);
// `limits`: a_max Q19.12 rad/s^2, j_max Q23.8 rad/s^3, both > 0. Only while configurable.
ExecStatus exec_limits(App& a, ctl::RefLimits limits);

// Hands a pending `speed` command to the ISR when the double buffer is free. Returns kOk when
// nothing was pending, the ISR has not taken the previous plan yet (retried later), or the plan
// was published; otherwise the planner's status (the command is then dropped).
ctl::PlanStatus service_speed_command(App& a);

}  // namespace hinf::app
