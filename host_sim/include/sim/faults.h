// Fault injection for the scenario runner: applies the scenario's [[fault]] entries to the
// emulator and the host side of the firmware conversation, and measures what the firmware and
// the power stage did (host_sim/README.md, "Fault injection"). Used by runner.cpp through a few
// calls per period; nothing here runs when the scenario has no [[fault]].
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "sim/config.h"
#include "sim/emulator.h"

namespace hinf::sim {

// What happened after one injected fault. Times in s (NaN = did not happen), latencies in PWM
// periods.
struct FaultResult {
  std::string kind;
  double t_inject_s = 0;
  double t_condition_s;       // physical condition crossed its trip level (see README), else t_inject_s
  double t_fault_state_s;     // first period end with the firmware's probe drive_state == fault
  double t_fault_line_s;      // first "fault ..." line from the firmware after the injection
  double t_gates_off_s;       // first gate-off (emulator) at or after the injection
  double latency_periods;     // (t_gates_off - t_inject) / Ts
  double latency_from_condition_periods;  // (t_gates_off - t_condition) / Ts
  double detect_latency_periods;          // (t_fault_state - t_inject) / Ts
  double peak_phase_current_A = 0;        // max |i_x| of the motor phases after the injection
  double peak_over_trip = 0;              // peak_phase_current_A / board i_trip_A
  double peak_switch_current_A = 0;       // shoot-through current of a shorted leg (0 if none)
  bool gates_were_off = false;            // gates already off at the injection
  bool watchdog = false;                  // the emulated watchdog expired
  int fault_code = -1;                    // from the firmware's fault line ("code=<n>"), -1 none
  std::string fault_text;                 // text before "; code="
  std::string snapshot;                   // everything after "snapshot "
  std::string fault_line;                 // the whole line
  std::vector<std::string> later_lines;   // "fault later ..." lines (faults found while in fault), in order
};

class FaultInjector {
 public:
  FaultInjector(const Scenario& sc, Emulator& emu);
  bool active() const { return !specs_.empty(); }
  // Command lines to send before `run` (inject, keepalive).
  std::vector<std::string> boot_commands() const;
  // Before each period (t = period start): applies the faults due.
  void before_period(double t_s);
  // Whether the firmware's main loop runs after this period (main_loop_hang).
  bool background_allowed(double t_s) const;
  // After each period: records the firmware state; `send` sends a command line (keep-alive).
  void after_period(double t_s, const std::function<void(const std::string&)>& send);
  // Every line from the firmware.
  void on_line(const std::string& line, double t_s);
  // Results (one per [[fault]], in file order) after the run.
  std::vector<FaultResult> finish() const;

 private:
  struct Live {
    FaultSpec spec;
    bool applied = false, ended = false;
    FaultResult r;
  };
  void apply(Live& f, double t_s);
  void end(Live& f);
  const Scenario& sc_;
  Emulator& emu_;
  std::vector<Live> specs_;
  double v_source0_ = 0;
  double extra_load_Nm_ = 0;
  double next_ping_s_ = 0;
  int current_ = -1;  // index of the fault being measured (the last applied)
};

}  // namespace hinf::sim
