// The outcome of a run against the scenario's [expect] (default: no fault). `hil run` exits 0
// when they agree and 4 when they differ (host_sim/README.md, "Exit status").
#pragma once

#include <string>
#include <vector>

#include "sim/config.h"
#include "sim/runner.h"

namespace hinf::sim {

struct Outcome {
  std::vector<std::string> expected;  // Scenario::expect_faults (any of them)
  std::string observed;  // the name of the run's first fault by time (sim/fault_names.h), or "none"
  double t_s = 0;        // when it was observed
  std::string detail;    // its Fault::kind
  bool as_expected = false;
};

Outcome outcome(const Scenario& sc, const Metrics& m);

// One line: "fault break_input at t = 0.60001 s, as the scenario expects" or "expected no fault,
// got fault loss_of_sync at t = ... s (firmware: fault ...)".
std::string describe(const Outcome& o);

}  // namespace hinf::sim
