// The runner's side of the firmware console: the setup command script, command lines into the
// HAL receive queue, reply lines out of its transmit queue and what the runner does with them.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hal_host/registers.h"
#include "run_plan.h"
#include "sim/faults.h"
#include "sim/runner.h"

namespace hinf::sim {

// The commands that configure and start the firmware for a run, in order: motor, design, angle
// source, inverter compensation, `id`, reference, the fault injector's boot commands, `run`.
std::vector<std::string> setup_commands(const RunPlan& plan, const std::vector<std::string>& boot_commands);

// The firmware's planner starts a `speed` command this many PWM periods after the runner sends
// it: its 40-period lead (firmware/app/executor.cpp, service_speed_command), the period until the
// main loop reads the line and the one until the ISR evaluates the plan. With it the firmware's
// reference (trace column omega_ref_fw_rpm) lags the runner's by half a period, as its sample
// instant does (sim.segments_reference checks the agreement).
inline constexpr std::uint64_t kSpeedCommandDelayPeriods = 42;

class FirmwareConsole;

// The `speed` commands of a profile = "segments" reference (Scenario::moves): each ramp's, sent
// kSpeedCommandDelayPeriods before its start so the firmware's move and the runner's reference
// begin in the same period. A ramp due before the drive runs stops the run (SimError naming it).
class SpeedCommands {
 public:
  SpeedCommands(const Scenario& sc, double Ts_s);
  // After period k (0-based): sends the command due then.
  void after_period(std::uint64_t k, double t_s, FirmwareConsole& console) {
    if (next_ < cmds_.size() && k + 1 >= cmds_[next_].period) send(t_s, console);
  }

 private:
  struct Cmd {
    std::uint64_t period;  // sent after the period ending at this count of periods
    std::string line;
    int segment_line;
    double t0_s;
  };
  void send(double t_s, FirmwareConsole& console);
  std::vector<Cmd> cmds_;
  std::size_t next_ = 0;
  std::string file_;
};

class FirmwareConsole {
 public:
  // mirror (may be null): every byte the firmware writes is also appended there (the bridge's
  // copy). With a bridge, an `err` line after end_setup() answers the bridge's client.
  FirmwareConsole(std::vector<std::uint8_t>* mirror, bool bridged) : mirror_(mirror), bridged_(bridged) {}

  void send(const std::string& line);
  bool has_output() const { return !hal::host::regs().tx.empty(); }
  // Reads what the firmware wrote: `ok id ...` names the controller (mt.controller), `fault ...`
  // lines go to mt.faults and the injector; an `err` line stops the run (SimError) unless the
  // command was optional or (after setup, with a bridge) it answers the bridge's client.
  void read_replies(double t_s, Metrics& mt, FaultInjector& inj);
  void end_setup() { setup_done_ = true; }

 private:
  void drain();

  std::vector<std::uint8_t>* mirror_;
  bool bridged_;
  bool setup_done_ = false;
  std::string partial_;
  std::vector<std::string> lines_;
  bool in_frame_ = false, frame_data_ = false;
};

}  // namespace hinf::sim
