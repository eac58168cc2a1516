// plot.png of a run directory: host_sim/plot/plot_run.py run with the configured Python.
#pragma once

#include <string>
#include <vector>

#include "sim/config.h"

namespace hinf::sim {

// The plot script's arguments after the run directory for a run of `sc` with `design` and
// `angle_source`: a title that names them and the plant's motor, the scenario's description as
// the subtitle, the paper's bounds ([paper]) and the project's target ([target], where it
// applies) as bands.
std::vector<std::string> plot_arguments(const Scenario& sc, const std::string& design, const std::string& angle_source);

// Runs `python plot_script out_dir args...`. Returns true when the script succeeded and
// out_dir/plot.png exists; otherwise says why on stderr and returns false.
bool write_plot(const std::string& python, const std::string& plot_script, const std::string& out_dir,
                const std::vector<std::string>& args);

}  // namespace hinf::sim
