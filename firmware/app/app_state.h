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
  // parameter speed_max: |speed| of `speed`/`ref constant`/`ref paper31`, Q15.16 rad/s; power-on:
  // the board's protection.speed_max_rpm (truncated to 0.1 rad/s, as the parameter holds it)
  std::int32_t speed_max_Q16 = static_cast<std::int32_t>(static_cast<std::int64_t>(board::speed_max_rpm * 6.283185307179586 / 60.0 * 10.0) * 65536 / 10);
  std::int32_t deadzone_mV = 0;              // parameter deadzone_comp as set (Config holds it in bus counts)
  bool plan_target_valid = false;  // the latest plan handed to the ISR ends at plan_target_Q16
  std::int32_t plan_target_Q16 = 0;
  bool fault_reported = false;
  std::uint8_t later_reported = 0U;  // entries of Shared::later reported (report_events)
  bool tables_ok = false;  // the boot check of the gain tables passed (init())
  // framed protocol front end and telemetry snapshot (frames.h: ownership rules there)
  FramesState frames;
};

App& app();

// Main loop: commands (commands.cpp). console_reset: the line reader empty (init()).
void console_reset();
void poll_commands();
void report_events();

}  // namespace hinf::app
