// plot.png of a run directory: host_sim/plot/plot_run.py run with the configured Python.
#pragma once

#include <string>

namespace hinf::sim {

// Runs `python plot_script out_dir title`. Returns true when the script succeeded and
// out_dir/plot.png exists; otherwise says why on stderr and returns false.
bool write_plot(const std::string& python, const std::string& plot_script, const std::string& out_dir, const std::string& title);

}  // namespace hinf::sim
