// The `robust` design family (tools/hinf_gains/README.md, "The robust design"): discrete augmented
// model in the controller's frame, filter DARE + control DARE per grid point in omega*.
#pragma once

#include <string>
#include <vector>

#include "run.h"

namespace hinf::gains {

RunOutputs run_robust(const Design& d, const RunOptions& opt);

// Table entry names (Az, Bz, Lk, K by matrix and index, then I0) and the exact table row at
// omega* = w0 (primary DARE solutions only; throws CheckError naming `where`). Used by the grid
// refinement (refine.h).
std::vector<std::string> robust_entry_names();
std::vector<double> robust_table_row(const Design& d, double w0, const std::string& where);

}  // namespace hinf::gains
