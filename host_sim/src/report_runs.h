// What `hil report`'s two tables share (report.cpp: the paper figures and their initial-angle
// sweep; tolerance_report.cpp: the tolerance suite): a series of metrics-only runs of one
// scenario from several initial rotor angles, and the tables' number format.
#pragma once

#include <cmath>
#include <cstdio>
#include <iomanip>
#include <sstream>
#include <string>
#include <vector>

#include "sim/runner.h"

namespace hinf::sim::report_detail {

struct AngleRuns {
  std::vector<double> theta;         // per run: the initial rotor angle (rad)
  std::vector<Metrics> m;            // per run: its metrics (empty where it stopped)
  std::vector<std::string> stopped;  // per run: "" or why the run stopped

  // Runs `sc` from initial angle theta_rad with `o` (no files, no plot, no progress). A run the
  // emulator stops is recorded with its reason and reported on stderr; returns whether it finished.
  bool run(const Scenario& sc, RunOptions o, const AppHooks& app, double theta_rad) {
    Scenario s = sc;
    s.theta0_rad = theta_rad;
    o.out_dir.clear();
    o.plot = false;
    o.progress = false;
    theta.push_back(theta_rad);
    try {
      m.push_back(run_scenario(s, o, app));
      stopped.emplace_back();
      return true;
    } catch (const SimError& e) {
      m.emplace_back();
      stopped.push_back(std::string("RUN STOPPED: ") + e.what());
      std::fprintf(stderr, "hil report: %s (initial angle %g rad): %s\n", sc.name.c_str(), theta_rad, e.what());
      return false;
    }
  }
};

// A table cell: `prec` significant digits, "—" for a value that is not finite (no run).
inline std::string fmt_num(double v, int prec = 3) {
  if (!std::isfinite(v)) return std::string("—");
  std::ostringstream os;
  os << std::setprecision(prec) << v;
  return os.str();
}

}  // namespace hinf::sim::report_detail
