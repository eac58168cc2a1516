// The robust_adapt design left out of an image (see control/adapt_law.h adapt_law_linked): the
// STM32 images link this object before the libraries, so neither drive/adapt_stage.cpp (its RUN
// stage) nor control/adapt_law.cpp (the law and its 39 KB table) is taken and the images stay
// within their budgets (hal/stm32g4/size_check.py: code <= 32 KiB, image <= 96 KiB) beside the
// `robust` design. `design robust_adapt` is refused there (app/commands.cpp): none of these runs.
#include "control/adapt_law.h"
#include "drive/law_step.h"

namespace hinf::drive {

// CALLED IN INTERRUPT CONTEXT (never: the design is refused).
Actuation adapt_stage(Drive& /*d*/, ctl::LawInput& /*in*/, const Sample& /*s*/) { return kZeroVoltage; }

}  // namespace hinf::drive

namespace hinf::ctl {

bool adapt_law_linked() { return false; }

void adapt_schedule(std::int32_t /*omega_Q16_radps*/, std::int32_t* work) {
  for (std::uint16_t e = 0; e < kAdaptWorkWords; ++e) work[e] = 0;
}

std::uint32_t AdaptLaw::kIdPeriods() { return 0U; }

void AdaptLaw::reset() { *this = AdaptLaw{}; }

std::int32_t AdaptLaw::l_rel_q29() const { return 0; }

// Zero voltage in a frame at rest. CALLED IN INTERRUPT CONTEXT (never: the design is refused).
LawOutput AdaptLaw::step(const LawInput& /*in*/) { return LawOutput{foc::DQ{0, 0}, theta_q32(), 0}; }

void AdaptLaw::commit(foc::DQ /*v_applied_pu*/, bool /*limited*/) {}

}  // namespace hinf::ctl
