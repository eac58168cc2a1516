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
