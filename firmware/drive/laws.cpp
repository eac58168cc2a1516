// The laws' reset and the gain scheduling of the table designs (laws.h).
#include "drive/laws.h"

#include "drive/image.h"
#include "tables/paper_20k_gains.h"

namespace hinf::drive {

// CALLED IN INTERRUPT CONTEXT (once per start) and from init.
void reset_laws(Laws& l, Design des, AngleSource angle) {
  // (only the designs the image carries, drive/image.h; the PI current loops also serve the
  // alignment and are reset where it begins)
  switch (des) {
    case Design::paper:
    case Design::paper_without_hinf:
      if constexpr (image::kPaper) {
        l.paper.reset();
        l.paper.set_angle_source(angle == AngleSource::sensor ? ctl::PaperAngleSource::sensor : ctl::PaperAngleSource::estimated);
      }
      break;
    case Design::robust:
      if constexpr (image::kRobust) l.robust.reset();
      break;
    case Design::robust_adapt:
      if constexpr (image::kRobustAdapt) l.adapt.reset();
      break;
    case Design::pi:
    default: l.pi.reset(); break;
  }
}

// MAIN LOOP.

// (cold: main-loop code, compiled for size like the other main-loop sources on the MCU)
[[gnu::cold]] void schedule_gains(Gains& g, const Shared& sh, Design des) {
  // (only the designs the image carries, drive/image.h)
  if (des == Design::paper || des == Design::paper_without_hinf) {
    if constexpr (image::kPaper) {
      const std::int32_t x = ctl::apply(sh.i_ref_published_pu.load(std::memory_order_relaxed), kPaperGrid.c);
      const bool compensator = des == Design::paper;
      if (g.paper_at.valid && g.paper_at.x_grid == x && g.paper_at.compensator == compensator) return;
      g.paper_at = Gains::PaperPoint{true, x, compensator};
      ctl::paper_schedule(kPaperCfg, tables::paper_20k::kTable, x, compensator, g.paper.begin_write());
      g.paper.publish();
    }
  } else if (des == Design::robust) {
    if constexpr (image::kRobust) {
      const std::int32_t w = sh.omega_ref_published_Q16.load(std::memory_order_relaxed);
      if (g.robust_at.valid && g.robust_at.omega_Q16 == w) return;
      g.robust_at = Gains::RobustPoint{true, w};
      ctl::robust_schedule(w, g.robust.begin_write());
      g.robust.publish();
    }
  } else if (des == Design::robust_adapt) {
    if constexpr (image::kRobustAdapt) {
      const std::int32_t w = sh.omega_ref_published_Q16.load(std::memory_order_relaxed);
      if (g.adapt_at.valid && g.adapt_at.omega_Q16 == w) return;
      g.adapt_at = Gains::RobustPoint{true, w};
      ctl::adapt_schedule(w, g.adapt.begin_write());
      g.adapt.publish();
    }
  }
}

}  // namespace hinf::drive
