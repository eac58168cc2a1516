// The ident state's period, out of line (drive/ident.h). CALLED IN INTERRUPT CONTEXT.
#include "drive/ident.h"

namespace hinf::drive {

Actuation state_ident(Drive& d, const Sample& s) { return ident_detail::state_ident_body(d, s); }

}  // namespace hinf::drive
