// The reference slots (setpoint.h).
#include "drive/setpoint.h"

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

}  // namespace hinf::drive
