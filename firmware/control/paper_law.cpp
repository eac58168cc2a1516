// The paper law is a class template on its compile-time configuration (paper_law.h), inlined into
// its RUN step (drive/law_step.h). This file instantiates it for the shipped 20 kHz table with the
// firmware's per-unit bases, so the control library's build (host and Cortex-M4, firmware flags:
// no float, no exceptions) compiles and checks the law and its configuration on its own; and it
// holds the law's main-loop part (gain preparation and scheduling).
#include "control/paper_law.h"

#include "control/gain_interp.h"
#include "control/paper_designs.h"
#include "units/per_unit.h"

namespace hinf::ctl::paper_detail {
// Every shift of this instantiation is a compile-time constant of kBuildCheck20k.
extern const PaperConfig kBuildCheck20k;
constexpr PaperConfig kBuildCheck20k =
    make_paper_config(kPaper20kDesign, kPaper20kLayout, pu::kIBase_A, pu::kVBase_V, static_cast<double>(pu::kPwmPeriodsPerSecond));
static_assert(kBuildCheck20k.ok, "paper_20k configuration fits the law's formats with the firmware's bases and PWM rate");
}  // namespace hinf::ctl::paper_detail

namespace hinf::ctl {
template class PaperLaw<paper_detail::kBuildCheck20k>;
}  // namespace hinf::ctl

namespace hinf::ctl {
// MAIN LOOP (cold: compiled for size). Rounds to nearest (ties up); |out| <= 2^28 by the
// alignment (no overflow).
[[gnu::cold]] void paper_prepare_gains(const PaperConfig& c, const std::int32_t* interpolated, std::int32_t* out) {
  for (unsigned e = 0; e < kPaperPreparedEntries; ++e) {
    const std::int64_t m = c.times_i_base[e] ? std::int64_t{interpolated[c.src[e]]} * c.i_base.m : interpolated[c.src[e]];
    out[e] = c.align[e] == 0U ? static_cast<std::int32_t>(m) : static_cast<std::int32_t>(fx::rshift_round(m, c.align[e]));
  }
}

// MAIN LOOP (cold: compiled for size).
[[gnu::cold]] void paper_schedule(const PaperConfig& c, const GainTable& table, std::int32_t x_grid, bool compensator,
                                  std::int32_t* out) {
  std::int32_t interp[kPaperMaxEntries];
  gain_interp(table, x_grid, interp);
  paper_prepare_gains(c, interp, out);
  if (!compensator) {  // u = -Ku xi = 0: the Ku rows are the last 6 prepared entries
    for (unsigned e = kPaperPreparedEntries - 6U; e < kPaperPreparedEntries; ++e) out[e] = 0;
  }
}
}  // namespace hinf::ctl
