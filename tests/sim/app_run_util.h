// Shared by the closed-loop tests that run an application through the scenario runner (the
// stand-in in closed_loop_test.cpp, the firmware in fw_closed_loop_test.cpp and fw_hinf_test.cpp).
#pragma once

#include <cstdlib>
#include <string>

#include "hal/hal.h"
#include "sim/runner.h"

namespace hinf::sim::test {

// The linked application's entry points.
inline const AppHooks kApp{&hinf::app::init, &hinf::app::isr_adc_eoc, &hinf::app::background};

// HINF_SIM_SHORT=1 (set under the sanitizers): shorter runs, same assertions.
inline bool short_mode() {
  const char* e = std::getenv("HINF_SIM_SHORT");
  return e && *e && *e != '0';
}

// config/scenarios/<name>
inline std::string scenario(const char* name) { return std::string(HINF_SOURCE_DIR) + "/config/scenarios/" + name; }

}  // namespace hinf::sim::test
