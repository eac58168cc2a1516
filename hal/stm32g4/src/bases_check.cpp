// Compiled with this image's own board constants (board/board_config.h of its board file), like
// board_check.cpp: a reference to the per-unit bases token of each firmware library the image
// links (units/per_unit.h), kept by the linker script (.link_checks, INFO: not in the image). An
// image linked with a control or drive library compiled with another board's bases fails to link:
// undefined reference to `void hinf::pu::bases_token<(hinf::pu::BasesLayer)0, <I_base uA>, ...>()'.
#include "units/per_unit.h"

namespace {
using hinf::pu::BasesLayer;
[[gnu::used, gnu::section(".hinf_link_checks")]] void (*const kBasesChecks[])() = {
    hinf::pu::kBasesToken<BasesLayer::control>, hinf::pu::kBasesToken<BasesLayer::drive>};
}  // namespace
