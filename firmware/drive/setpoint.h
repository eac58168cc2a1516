// The speed reference as four slots: the paper's (31) read in rpm and in rad/s (ROM tables,
// C^2-blended, scaled by Config::scale_Q24) and the two run-time plan slots (Config::plan, the
// double buffer of drive/state.h).
#pragma once

#include <cstdint>

#include "control/reference.h"
#include "drive/drive.h"
#include "drive/state.h"

namespace hinf::drive {

// The profile of a slot (ROM table or plan buffer). CALLED IN INTERRUPT CONTEXT (and the main loop).
ctl::RefProfile slot_profile(const Config& cfg, std::uint8_t slot);
// Sample of a slot at period n with the slot's scale; the caller's cursor. MAIN LOOP (the ISR
// evaluates its own slot in the RUN state).
ctl::RefSample slot_sample(const Config& cfg, std::uint8_t slot, std::uint32_t n, ctl::RefCursor& cursor);

// The reference of the period the ISR runs next (Shared::RefAhead): the sample of the active slot
// at n_published and i* (21), what state_run would compute (drive/sequencer.h), so the ISR's RUN
// period skips ref_eval, the scale and i* when no ISR call came in between. MAIN LOOP (at the end
// of each pass).
void ref_ahead(Drive& d);

// The slot's scale applied to a sample of a ROM slot, in place (scale 1.0: exact, skipped); plan
// slots are planned in their final units. CALLED IN INTERRUPT CONTEXT.
[[gnu::always_inline]] inline void scale(const Config& cfg, std::uint8_t slot, ctl::RefSample& r) {
  if (slot < kSlotPlan0 && cfg.scale_Q24[slot] != (1 << 24)) r = ctl::ref_scale(r, cfg.scale_Q24[slot]);
}

}  // namespace hinf::drive
