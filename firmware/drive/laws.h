// The control laws of the RUN state as this firmware builds them (board and motor at compile
// time), their states, the scheduled-gain double buffers the ISR reads and the main-loop
// scheduling that fills them.
#pragma once

#include <cstdint>
#include <type_traits>

#include "control/gain_interp.h"
#include "control/paper_constants.h"
#include "control/paper_law.h"
#include "control/pi_law.h"
#include "control/adapt_law.h"
#include "control/robust_law.h"
#include "drive/image.h"
#include "drive/state.h"
#include "foc/transforms.h"
#include "image/image_tables.h"
#include "units/per_unit.h"

namespace hinf::drive {

// The law slot of a design the image does not carry (drive/image.h): no state, never run (every
// call of it is in a discarded `if constexpr` branch), and no table.
struct AbsentLaw {
  void reset() {}
  void set_angle_source(ctl::PaperAngleSource) {}
  void commit(foc::DQ, bool) {}
};

// paper: table paper_20k (20 kHz, L = 359 mH) at the firmware's bases and PWM rate, in an image
// that carries the design (its layout: the generated image/image_tables.h)
inline constexpr ctl::PaperConfig kPaperCfg =
    image::kPaper ? ctl::make_paper_config(ctl::kPaper20kDesign, *image::kPaper20kLayout, pu::kIBase_A, pu::kVBase_V,
                                           static_cast<double>(pu::kPwmPeriodsPerSecond))
                  : ctl::PaperConfig{};
static_assert(kPaperCfg.ok || !image::kPaper, "paper_20k fits the law's formats at the firmware's bases and PWM rate");
using PaperLaw = std::conditional_t<image::kPaper, ctl::PaperLaw<kPaperCfg>, AbsentLaw>;
// i* (Q1.31 pu) -> the paper table's grid units
inline constexpr ctl::CoefBuild kPaperGrid =
    image::kPaper ? ctl::paper_grid_per_pu(pu::kIBase_A, image::kPaper20kGridShift) : ctl::CoefBuild{};
static_assert(kPaperGrid.ok || !image::kPaper, "paper grid coefficient");

// The laws' states (one of them runs: Config::design). ISR-owned.
struct Laws {
  ctl::PiLaw pi;
  PaperLaw paper;
  ctl::RobustLaw robust;
  ctl::AdaptLaw adapt;
};

// Back to the initial state of the law of design `des`, the paper law's frame on `angle` (entering
// RUN, and at start-up). Only that law runs until the next start (the design changes only while
// idle; the PI current loops of the alignment are reset when it begins), so the others are left
// as they are: the start's period is not charged with resetting four laws. Once per start: out of
// line. CALLED IN INTERRUPT CONTEXT (and from init).
void reset_laws(Laws& l, Design des, AngleSource angle);

// The scheduled gains of the table designs: the main loop writes the buffer the ISR is not
// reading and publishes it (control/gain_interp.h GainBuffer); the ISR reads the latest.
struct Gains {
  ctl::GainBuffer<ctl::kPaperPreparedEntries> paper;  // paper_prepare_gains's buffer (paper_law.h)
  ctl::GainBuffer<ctl::kRobustWorkWords> robust;       // robust_schedule's working buffer (robust_law.h)
  ctl::GainBuffer<ctl::kAdaptWorkWords> adapt;         // adapt_schedule's (adapt_law.h)
  // MAIN LOOP: the scheduling point of each published buffer (valid = computed since start-up)
  struct PaperPoint {
    bool valid = false;
    std::int32_t x_grid = 0;   // i* in the table's grid units
    bool compensator = true;   // false: paper_without_hinf (Ku rows zeroed)
  } paper_at;
  struct RobustPoint {
    bool valid = false;
    std::int32_t omega_Q16 = 0;  // omega*, Q15.16 rad/s
    std::int32_t step_Q16 = 0;   // the largest |omega* - omega_Q16| these gains stand for (0: exact)
  } robust_at, adapt_at;
};

// The robust table is interpolated again once omega* has moved by more than 2^-kScheduleStepLog2
// of the width of the grid interval at the published point (gain_interp's return): every entry is
// then within 1/32 of its change across that interval of the table's value at omega* (within 1/4
// of a neighbour's where omega* has crossed into one up to 8x narrower, the most the shipped grid
// has), and the point lags omega* by at most 0.31 rad/s (a 10 rad/s interval), well inside the
// speed error omega* already stands for (25 rpm = 2.6 rad/s). Fig. 4: 9 521 interpolations instead
// of 71 540. robust_adapt reschedules on every change: its Fig. 4 worst over 32 angles (24.7 rpm
// against a must of 25) does not stay under the must with any step tried (drive/README.md).
inline constexpr unsigned kScheduleStepLog2 = 5U;

// MAIN LOOP: the gains of design `des` at the scheduling variable the ISR published (i* for the
// paper table, omega* for the robust ones) into the buffer the ISR does not read, then published.
// A scheduling point the published buffer stands for (i*: the same grid value; omega*: within the
// step above, for robust_adapt the same value) has nothing to redo: the ISR keeps reading the
// same, complete buffer. Designs without a table (pi): nothing.
void schedule_gains(Gains& g, const Shared& sh, Design des);

}  // namespace hinf::drive
