// The control library's link-time token of the per-unit bases it is compiled with
// (units/per_unit.h bases_token): a board image links only with the token of its own board's bases.
#include "units/per_unit.h"

namespace hinf::pu {
template <BasesLayer kLayer, std::uint32_t kIBase_uA, std::uint32_t kVBase_uV, std::uint32_t kPwm_Hz>
void bases_token() {}
template void bases_token<BasesLayer::control, kIBaseToken_uA, kVBaseToken_uV, kPwmPeriodsPerSecond>();
}  // namespace hinf::pu
