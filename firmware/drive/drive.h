// Everything the per-period pipeline works on (drive/step.h), grouped by owner (drive/state.h).
#pragma once

#include "drive/laws.h"
#include "drive/record.h"
#include "drive/state.h"

namespace hinf::drive {

struct Drive {
  IsrState isr;
  Config cfg;
  Shared shared;
  PeriodRecord record;  // ISR-written every period; the main loop reads it under Shared::n_published
  FaultSnapshot snap;   // ISR-written in enter_fault; the main loop reads it after Shared::fault
  Laws laws;            // ISR-owned
  Gains gains;          // the main loop schedules, the ISR reads (drive/laws.h)
};

// The power stage as the protections and the sequencer use it: the HAL glue passes one that calls
// the HAL, a unit test a fake (a template parameter: no call through a pointer in the ISR).
// Members:
//   void gates_off();      all six switches off at once
//   bool gates_on();       false: refused (break latched)
//   bool break_latched();  the hardware break (overcurrent comparator) has tripped
//   void break_clear();    re-arms the break latch

}  // namespace hinf::drive
