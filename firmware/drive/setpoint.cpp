// The reference slots (setpoint.h).
#include "drive/setpoint.h"

#include <atomic>

#include "control/motor_ff.h"
#include "units/per_unit.h"

namespace hinf::drive {
namespace {

// ROM reference tables: the paper's (31) in both readings, C^2-blended (20 ms blends).
constexpr auto kPaperRpm = ctl::build_paper31<pu::kPwmPeriodsPerSecond>(ctl::SpeedUnit::rpm);
constexpr auto kPaperRad = ctl::build_paper31<pu::kPwmPeriodsPerSecond>(ctl::SpeedUnit::rad_s);
static_assert(kPaperRpm.ok && kPaperRad.ok, "paper profile (31) blends at this PWM rate");

}  // namespace

// CALLED IN INTERRUPT CONTEXT (and the main loop).
ctl::RefProfile slot_profile(const Config& cfg, std::uint8_t slot) {
  switch (slot) {
    case kSlotPaperRpm: return kPaperRpm.profile();
    case kSlotPaperRad: return kPaperRad.profile();
    case kSlotPlan0: return cfg.plan[0].profile();
    default: return cfg.plan[1].profile();
  }
}

ctl::RefSample slot_sample(const Config& cfg, std::uint8_t slot, std::uint32_t n, ctl::RefCursor& cursor) {
  ctl::RefSample r = ctl::ref_eval(slot_profile(cfg, slot), n, cursor);
  scale(cfg, slot, r);
  return r;
}

// MAIN LOOP. The tag is invalid (isr_calls - 1) while the sample is written and names the ISR
// call count read before everything else, so an ISR call in between makes it stale.
void ref_ahead(Drive& d) {
  Shared& sh = d.shared;
  Shared::RefAhead& a = sh.ref_ahead;
  const std::uint32_t calls = sh.isr_calls.load(std::memory_order_acquire);
  a.tag.store(calls - 1U, std::memory_order_relaxed);
  std::atomic_signal_fence(std::memory_order_seq_cst);
  const std::uint32_t n = sh.n_published.load(std::memory_order_acquire);
  const std::uint8_t slot = sh.ref_active.load(std::memory_order_acquire);
  ctl::RefCursor cursor{a.cursor};
  a.ref = slot_sample(d.cfg, slot, n, cursor);
  a.i_ref = ctl::current_reference(a.ref, ctl::kMotorFeedforward);
  a.n = n;
  a.slot = slot;
  a.cursor = cursor.index;
  std::atomic_signal_fence(std::memory_order_release);
  a.tag.store(calls, std::memory_order_relaxed);
}

}  // namespace hinf::drive
