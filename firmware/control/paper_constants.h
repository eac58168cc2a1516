// The `paper`-family designs' constants (their motor, Table 1, and current gains) and the tables'
// scheduling coefficient, without their tables (which an image without the paper design does not
// have; drive/modulator.h and app/sync.cpp use the constants in every image). They repeat the design files
// config/designs/{paper_20k,paper_fast}.toml and their motor file (config/motors/table1_L359m.toml);
// a test (tests/unit/paper_law_test.cpp, PaperDesigns.MatchDesignFiles) fails when they drift apart.
#pragma once

#include "control/paper_law.h"

namespace hinf::ctl {

// Table 1 as printed (L = 359 mH), KT defaulted to 1.5 p phi (the motor file gives none).
inline constexpr double kPaperKT_NmPerA = 1.5 * 1.0 * 24.5e-3;
// paper_20k.toml: the synthesis retuned for 20 kHz, kd = kq = 8e3 rad/s.
inline constexpr PaperDesign kPaper20kDesign{4.3, 359e-3, 24.5e-3, 0.157e-3, 1.1e-6, kPaperKT_NmPerA, 1, 8e3, 8e3};
// paper_fast.toml: the printed gains kd = 25e3, kq = 36e3 rad/s at 40 kHz.
inline constexpr PaperDesign kPaperFastDesign{4.3, 359e-3, 24.5e-3, 0.157e-3, 1.1e-6, kPaperKT_NmPerA, 1, 25e3, 36e3};

// The scheduling variable of the tables (i* in A, grid units 2^kGridShift) from i* in current pu:
// x_grid = i_pu * I_base * 2^(grid_shift - 31). COMPILE TIME ONLY (the coefficient; apply it
// with ctl::apply in the main loop before gain_interp).
constexpr CoefBuild paper_grid_per_pu(double i_base_A, int grid_shift) {
  double s = i_base_A;
  for (int k = 0; k < 31 - grid_shift; ++k) s /= 2.0;
  for (int k = 0; k < grid_shift - 31; ++k) s *= 2.0;
  return make_coef(s);
}

}  // namespace hinf::ctl
