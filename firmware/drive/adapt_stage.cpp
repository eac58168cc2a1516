// The RUN stage of the robust_adapt design (drive/law_step.h adapt_stage), in its own object so an
// image can leave the design out (drive/adapt_absent.cpp).
#include "drive/law_step.h"

namespace hinf::drive {

// CALLED IN INTERRUPT CONTEXT.
Actuation adapt_stage(Drive& d, ctl::LawInput& in, const Sample& s) { return law_step_body<ctl::AdaptLaw, true>(d.laws.adapt, in, s, d); }

}  // namespace hinf::drive
