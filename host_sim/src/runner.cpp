// Scenario runner (see sim/runner.h): one run as a sequence of named steps, each in its own file
// (run_plan: options -> plan and emulator configuration; scenario_inputs: load, variations,
// perturbation per period; firmware_console: setup script and replies; period_signals,
// run_metrics, trace_writer: what each period gives; progress_bar; plot).
#include "sim/runner.h"

#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <optional>

#include "firmware_console.h"
#include "period_signals.h"
#include "plot.h"
#include "inverter_record.h"
#include "progress_bar.h"
#include "run_metrics.h"
#include "run_plan.h"
#include "scenario_inputs.h"
#include "trace_writer.h"

namespace hinf::sim {

namespace fs = std::filesystem;

Metrics run_scenario(const Scenario& sc_in, const RunOptions& opt, const AppHooks& app) {
  const RunPlan plan = plan_run(sc_in, opt);
  const Scenario& sc = plan.sc;
  Metrics mt;
  mt.scenario = sc.name;
  mt.design = plan.design;
  mt.motor = sc.motor.name;
  mt.motor_source = plan.motor_source;
  mt.angle_source = plan.angle_source;
  mt.duration_s = plan.duration_s;
  mt.settle_time_s = plan.settle_time_s;

  Emulator emu(emulator_config(sc));  // resets the HAL registers
  ScenarioInputs inputs(sc, emu.Ts_s());
  emu.inputs = [&inputs, &emu](double t) { return inputs(t, emu.state().omega_rad_s); };
  // ISR wrapper: the true angle at the ISR instant, next to the firmware's estimate
  std::uint32_t theta_isr_q32 = 0;
  std::uint64_t isr_calls = 0;
  emu.isr = [&]() {
    app.isr();
    theta_isr_q32 = emu.theta_isr_q32();
    ++isr_calls;
  };
  FaultInjector inj(sc, emu);  // [[fault]] entries (sim/faults.h); inert without them

  // setup: the command script, queued before init, answered by the first background()
  std::vector<std::uint8_t> bridge_tx;
  FirmwareConsole console(opt.bridge ? &bridge_tx : nullptr, opt.bridge != nullptr);
  for (const std::string& c : setup_commands(plan, inj.boot_commands())) console.send(c);
  app.init();
  app.background();
  console.read_replies(0, mt, inj);
  console.end_setup();
  SpeedCommands speed_cmds(sc, emu.Ts_s());  // a segments reference's ramps (none otherwise)

  std::optional<TraceWriter> trace;
  if (!opt.out_dir.empty()) trace.emplace(opt.out_dir, plan.decimation, sc.motor);
  std::optional<InverterRecord> inverter;
  if (opt.inverter_record && !opt.out_dir.empty()) {
    inverter.emplace(opt.out_dir);
    emu.enable_interval_record(true);
  }

  // the period loop
  const auto n = static_cast<std::uint64_t>(std::llround(plan.duration_s / emu.Ts_s()));
  ProgressBar progress(sc.name, opt.progress);
  const auto wall0 = std::chrono::steady_clock::now();
  const std::clock_t cpu0 = std::clock();
  MetricsAccumulator acc(mt, emu);
  const bool faults = inj.active();  // without [[fault]] entries the injector's hooks do nothing
  std::uint64_t k = 0;
  for (; k < n; ++k) {
    if (opt.stop && *opt.stop) break;
    if (faults) inj.before_period(emu.t_s());
    emu.step_period();
    const double t = emu.t_s();
    if (!faults || inj.background_allowed(t)) app.background();
    if (faults) inj.after_period(t, [&console](const std::string& c) { console.send(c); });
    speed_cmds.after_period(k, t, console);
    if (console.has_output()) console.read_replies(t, mt, inj);
    if (opt.bridge) {
      opt.bridge->period(t, isr_calls, theta_isr_q32, bridge_tx);
      bridge_tx.clear();
    }
    const PeriodSignals s = observe_period(emu, sc, theta_isr_q32, t);
    acc.add(s, emu);
    if (trace) trace->period(k, s, emu);
    if (inverter) inverter->period(emu);
    progress.update(k + 1, n, t);
  }
  progress.finish();

  acc.finish(emu);
  mt.injected = inj.finish();
  mt.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  mt.cpu_s = static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC;
  mt.periods = k;
  if (k < n) {
    mt.interrupted = true;
    mt.requested_duration_s = mt.duration_s;
    mt.duration_s = emu.t_s();
  }
  mt.real_time_factor = mt.wall_s > 0 ? mt.duration_s / mt.wall_s : 0;

  if (!opt.out_dir.empty()) {
    trace->close();
    std::ofstream js(fs::path(opt.out_dir) / "metrics.json");
    js << metrics_json(mt);
    js.close();
    if (opt.plot && !mt.interrupted) {
      mt.plot_written = write_plot(opt.python, opt.plot_script, opt.out_dir, plot_arguments(sc, mt.design, mt.angle_source));
    }
  }
  return mt;
}

}  // namespace hinf::sim
