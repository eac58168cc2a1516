// One run of the tool: solve, check, discretise, quantise; produce the three outputs in memory.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "design.h"
#include "table.h"

namespace hinf::gains {

struct RunOptions {
  bool dre = true;                  // integrate the DREs along the reference (paper family)
  std::string discrete_check;       // "" = from the design file, else "require" / "report"
  double dre_rtol = 1e-8;           // DRE tolerance (per entry, relative; see dre.h)
};

// Robustness of a robust-family table (robust.cpp): largest range tolerated along each axis
// and, with a declared [robustness] box, the worst spectral radius and load response in it.
struct BoxFigures {
  bool present = false, ok = false;
  double tol_R_lo = 0, tol_R_hi = 0, tol_L_lo = 0, tol_L_hi = 0;  // effective ohm, H
  double Re_lo = 0, Re_hi = 0, L_lo = 0, L_hi = 0;                // the declared box, effective
  double rho_max = 0, w_worst = 0, R_worst = 0, L_worst = 0;
  double load5_max = 0, load5_w = 0, load5_R = 0, load5_L = 0;    // rad/s per N m at 5 Hz
  double loaddc_max = 0;                                          // rad/s per N m
  double stuck_rho_max = 0;  // with estimators declared: the box a stuck estimate gives (reported)
};

// Figures a test or the benchmark may want without parsing the report.
struct RunFigures {
  double max_residual_rel = 0;      // over every Riccati solution, SI units
  double max_residual_rel_scaled = 0;
  double max_second_method_diff = 0;
  double max_interp_err_of_range = 0;   // midpoints, used entries
  double interp_err_outside_emf_onset = 0;  // robust: excluding the back-EMF onset intervals
  double sens_rho_max = 0;              // robust: max spectral radius with R or L off by 10 %
  double load_5Hz_max_radps_per_Nm = 0; // robust: frozen-loop speed error per N m at 5 Hz
  BoxFigures box;                       // robust: robustness over the declared box
  double max_quant_err_over_bound = 0;  // <= 1 by construction
  double rho_delay_max = 0, rho_delay_mid_max = 0;
  double min_rate_delay_Hz = 0, min_rate_nodelay_Hz = 0;
  double dre_P_max_rel = 0, dre_Z_used_max_rel = 0;  // paper: DRE vs frozen table
  long dre_steps = 0;
  double condZ_max = 0, Z33_max = 0;
  bool discrete_ok = false;
  size_t base_points = 0, grid_points = 0;  // grid before / after the refinement (refine.h)
  int refine_passes = 0;
  // Worst midpoint interpolation error / range per entry class (matrix name: "P", "Z", "Az", ...).
  std::vector<std::pair<std::string, double>> interp_by_class;
};

struct RunOutputs {
  std::string header, csv, report;
  std::string header_name, csv_name, report_name;  // file names (no directory)
  std::vector<std::string> warnings;  // printed to stderr
  std::string discrete_failure;       // non-empty when the discrete check failed
  RunFigures fig;
  TableSpec table;
  Quantised quant;
};

// Throws InputError / CheckError. A failed discrete check throws CheckError when the design
// (or the option) says "require"; with "report" it fills discrete_failure and clears the flag.
RunOutputs run_design(const Design& d, const RunOptions& opt);

// The adaptive grid refinement run_design applies first (refine.h): replaces d.grid.values by the
// refined grid and fills d.grid.refined / refine_passes / refine_summary / how. Throws CheckError
// when the budget cannot be met within [grid] max_points.
void refine_design(Design& d);

}  // namespace hinf::gains
