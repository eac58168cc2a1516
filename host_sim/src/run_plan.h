// What one run is: the scenario with the command line's overrides applied, and the emulator
// configuration it maps to (run_scenario's first step).
#pragma once

#include <string>

#include "sim/config.h"
#include "sim/emulator.h"
#include "sim/runner.h"

namespace hinf::sim {

struct RunPlan {
  Scenario sc;  // the scenario, with the plant's motor (design table or --motor) when that differs
  std::string design, angle_source;
  std::string motor_source;  // "--motor" | "design table" | "scenario"
  double duration_s = 0, settle_time_s = 0;
  int decimation = 1;
};

// Applies opt to sc: design, plant motor (design_motor_file), angle source, duration, decimation.
// Throws ConfigError (bad option, unreadable motor or design file, board differing from the
// firmware's).
RunPlan plan_run(const Scenario& sc, const RunOptions& opt);

// The emulated plant, inverter, bus and ADC of a scenario.
EmulatorConfig emulator_config(const Scenario& sc);

}  // namespace hinf::sim
