// The laws' reset and the gain scheduling of the table designs (laws.h).
#include "drive/laws.h"

#include "drive/image.h"
#include "image/image_tables.h"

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

void schedule_gains(Gains& g, const Shared& sh, Design des) {
  // (only the designs the image carries, drive/image.h)
  if (des == Design::paper || des == Design::paper_without_hinf) {
    if constexpr (image::kPaper) {
      const std::int32_t x = ctl::apply(sh.i_ref_published_pu.load(std::memory_order_relaxed), kPaperGrid.c);
      const bool compensator = des == Design::paper;
      if (g.paper_at.valid && g.paper_at.x_grid == x && g.paper_at.compensator == compensator) return;
      g.paper_at = Gains::PaperPoint{true, x, compensator};
      ctl::paper_schedule(kPaperCfg, *image::kPaper20kTable, x, compensator, g.paper.begin_write());
      g.paper.publish();
    }
  } else if (des == Design::robust || des == Design::robust_adapt) {
    const bool adapt = des == Design::robust_adapt;
    Gains::RobustPoint& at = adapt ? g.adapt_at : g.robust_at;
    const std::int32_t w = sh.omega_ref_published_Q16.load(std::memory_order_relaxed);
    const std::int64_t dw = std::int64_t{w} - at.omega_Q16;
    if (at.valid && dw <= at.step_Q16 && -dw <= at.step_Q16) return;
    std::int32_t step = 0;  // robust_adapt: every change of omega* (drive/laws.h)
    if (adapt) {
      if constexpr (image::kRobustAdapt) {
        ctl::adapt_schedule(w, g.adapt.begin_write());
        g.adapt.publish();
      }
    } else {
      if constexpr (image::kRobust) {
        step = ctl::robust_schedule(w, g.robust.begin_write()) >> kScheduleStepLog2;
        g.robust.publish();
      }
    }
    at = Gains::RobustPoint{true, w, step};
  }
}

}  // namespace hinf::drive
