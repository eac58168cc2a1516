// Scenario runner: scenario -> emulator + firmware application, trace CSV, metrics JSON, plots.
#pragma once

#include <csignal>
#include <cstdint>
#include <string>
#include <vector>

#include "sim/config.h"
#include "sim/emulator.h"
#include "sim/faults.h"

namespace hinf::sim {

// The firmware application's entry points (hinf::app::* of the linked app).
struct AppHooks {
  void (*init)();
  void (*isr)();
  void (*background)();
};

// Optional byte-stream bridge (`hil run --tcp/--pty`): called after every PWM period with the
// emulated time, the number of ISR calls so far, the true electrical angle at the last ISR
// instant, and every byte the firmware wrote in that period (console text and frames, as
// written; the runner still reads the console lines itself). The bridge may push bytes into
// hal::host::regs().rx: the firmware reads them at its next background(). With a bridge, an
// `err` line after the setup commands answers the bridge's client and does not stop the run.
struct StreamBridge {
  virtual ~StreamBridge() = default;
  virtual void period(double t_s, std::uint64_t isr_calls, std::uint32_t theta_isr_q32, std::vector<std::uint8_t>& tx) = 0;
};

struct RunOptions {
  std::string out_dir;      // empty: no files written
  std::string design;       // overrides scenario.design when not empty
  std::string angle;        // overrides scenario.angle_source when not empty ("true" | "estimated")
  std::string motor_file;   // overrides scenario.motor when not empty (config/motors/*.toml)
  double duration_s = 0;    // overrides scenario.duration_s when > 0
  int decimation = 0;       // overrides output.decimation when > 0
  bool progress = false;    // progress bar on stderr
  bool plot = true;
  bool inverter_record = false;  // run: out_dir/inverter.csv (src/inverter_record.h), a diagnostic of the inverter
  std::string python;       // interpreter for the plot script
  std::string plot_script;  // host_sim/plot/plot_run.py
  StreamBridge* bridge = nullptr;  // hil --tcp/--pty (not owned)
  // Set to non-zero (by a signal handler) to end the run after the period in progress: the trace
  // and the metrics cover what ran (Metrics::interrupted), no plot is drawn.
  const volatile std::sig_atomic_t* stop = nullptr;
};

struct Fault {
  double t_s;
  std::string kind;  // what was observed, in words (metrics.json)
  std::string name;  // sim/fault_names.h: the firmware's code, or break_input (hardware trip) / watchdog (emulated IWDG)
};

struct Metrics {
  std::string scenario, controller, design, angle_source, iq_ref_source;
  std::string motor, motor_source;  // the plant's motor file name, and why (scenario, design table, --motor)
  double duration_s = 0, settle_time_s = 0;
  double max_abs_id_A = 0, max_abs_iq_err_A = 0, max_speed_err_rpm = 0, max_abs_angle_err_rad = 0;
  bool angle_published = false;
  double peak_phase_voltage_V = 0, peak_phase_current_A = 0;
  double rms_speed_err_rpm = 0;
  double voltage_limited_fraction = 0;  // of the RUN periods after settle_time_s with the limit active (probe user1)
  bool gates_on_at_end = false;  // the bridge was enabled when the run ended (false after a fault trip)
  std::vector<Fault> faults;
  double real_time_factor = 0, wall_s = 0;  // emulated s per wall-clock s of the run loop
  double cpu_s = 0;                          // process CPU time of the run loop (load-independent)
  std::uint64_t periods = 0;
  double energy_in_J = 0, energy_balance_rel_err = 0;
  std::vector<FaultResult> injected;  // one per [[fault]] of the scenario (sim/faults.h)
  bool interrupted = false;           // RunOptions::stop ended the run early: duration_s is what ran,
  double requested_duration_s = 0;    //   of this (set only then)
  bool plot_written = false;          // plot.png of this run exists
};

// Runs one scenario (src/runner.cpp; its parts in src/: run_plan, scenario_inputs,
// firmware_console, period_signals, run_metrics, trace_writer, progress_bar, plot). The plant is
// opt.motor_file if set, else the motor of the design's gain table (design_motor_file: `paper`
// runs on the printed L = 359 mH its tables were made for), else the scenario's motor. Throws
// ConfigError (bad option), SimError (non-finite plant state, the firmware refusing a command).
// Writes trace.csv, metrics.json and plot.png into out_dir.
Metrics run_scenario(const Scenario& sc, const RunOptions& opt, const AppHooks& app);

// metrics.json (src/metrics_json.cpp).
std::string metrics_json(const Metrics& m);

// `hil report` (src/report.cpp): runs every scenario file (sorted by figure), once per angle source in `angles`
// (empty: the scenario's own or opt.angle), into out_dir/<name>_angle_<source>/, and writes
// out_dir/report.md. A run the firmware refuses (e.g. an angle source it lacks) becomes a row
// saying so; a run that stops (non-finite state) becomes a row saying so and counts as failed.
struct ReportResult {
  std::string path;
  int runs_ok = 0, runs_refused = 0, runs_failed = 0;
  // the initial-angle sweep (run_report's initial_angles): per swept row, the largest speed error
  // after the settle time from each angle (NaN where the run stopped), and the main row's
  struct SweepRow {
    std::string scenario, design;
    double main_max_speed_err_rpm = 0;
    std::vector<double> max_speed_err_rpm;
  };
  std::vector<SweepRow> sweeps;
};
// `designs` (empty: the scenario's own or opt.design): each scenario runs once per design and angle
// (run_scenario puts each design on the motor its gain table was made for: design_motor_file); a
// scenario whose own design (or opt.design) is not in `designs` runs with that design alone.
// initial_angles (rad, may be empty): each sensorless (angle `estimated`) row that ran without a
// fault is run again from each initial rotor angle (metrics only) and report.md gets a section with
// the per-angle largest speed error, its worst and median.
ReportResult run_report(const std::vector<std::string>& scenario_files, const RunOptions& opt, const AppHooks& app,
                        const std::vector<std::string>& angles, const std::vector<std::string>& designs = {},
                        const std::vector<double>& initial_angles = {});

// `hil report --suite tolerance` (src/tolerance_report.cpp): each scenario file from n_angles
// initial rotor angles (2 pi k / n_angles wrapped to [-pi, pi); metrics only, no per-run files),
// out_dir/report.md with one row per case: the worst largest speed error (and the median), the
// worst largest angle error and voltage-limited share, the peak phase current, the outcome.
ReportResult run_tolerance_report(const std::vector<std::string>& scenario_files, const RunOptions& opt, const AppHooks& app,
                                  int n_angles);

// The motor file of the gain table a firmware design runs with: config/designs/<table>.toml,
// [design] motor (table: paper -> paper_20k, the 20 kHz table the firmware uses; robust -> robust),
// found from the scenario file's folder (../designs). Empty when the design has no table (pi).
// Throws ConfigError when the design file exists but has no readable motor key.
std::string design_motor_file(const std::string& design, const Scenario& sc);

}  // namespace hinf::sim
