// The drive's power-stage port (drive/drive.h) on the HAL: gates and break latch.
#pragma once

#include "hal/hal.h"

namespace hinf::app {

struct HalPower {
  static void gates_off() { hal::gates_disable(); }
  static bool gates_on() { return hal::gates_enable(); }
  static bool break_latched() { return hal::break_latched(); }
  static void break_clear() { hal::break_clear(); }
};

}  // namespace hinf::app
