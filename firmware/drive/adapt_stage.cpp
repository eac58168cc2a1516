// The RUN stage of the robust_adapt design (drive/law_step.h adapt_stage), out of line: the
// design's code runs from flash.
#include "drive/law_step.h"

namespace hinf::drive {

// CALLED IN INTERRUPT CONTEXT.
Actuation adapt_stage(Drive& d, ctl::LawInput& in, const Sample& s) { return law_step_body<ctl::AdaptLaw, true>(d.laws.adapt, in, s, d); }

}  // namespace hinf::drive
