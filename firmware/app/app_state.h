// The firmware application's state: the drive's (drive/drive.h: ISR-owned, configuration,
// shared) and what only the main loop uses (the command front ends, the reference selection,
// the fault report). Internal to firmware/app (app.cpp: the ISR glue; main_loop.cpp: init and
// background; commands.cpp, frames.cpp, executor.cpp); tests read it.
#pragma once

#include <cstdint>

#include "app/frames.h"  // framed protocol state (member `frames`)
#include "control/reference.h"
#include "drive/drive.h"

namespace hinf::app {

using drive::AngleSource;
using drive::Design;
using drive::DriveState;
using drive::FaultCode;

struct App {
  drive::Drive drive;
  std::uint8_t probe_rr = 0U;  // ISR: round-robin index of the diagnostic probe (app.cpp)
  // ---- main loop only ----
  std::uint8_t ref_start_slot = drive::kSlotPaperRpm;  // slot selected by `ref`, armed by `run`
  ctl::RefLimits limits{1000 * 4096, 100000 * 256};      // 1000 rad/s^2, 1e5 rad/s^3 (command `limits`)
  bool constant_ref = false;                            // `ref constant`/`ref zero`/`speed`: plan a ramp at `run`
  std::int32_t constant_target_Q16 = 0;
  bool speed_cmd_pending = false;  // a `speed` command waiting for the plan double buffer
  std::int32_t speed_cmd_target_Q16 = 0;
  bool fault_reported = false;
  bool tables_ok = false;  // the boot check of the gain tables passed (init())
  // framed protocol front end and telemetry snapshot (frames.h: ownership rules there)
  FramesState frames;
};

App& app();

// Main loop: commands (commands.cpp).
void poll_commands();
void report_events();

}  // namespace hinf::app
