// hil_bench: emulator speed on the 10 s paper scenario (Fig. 4 set-up: reference (31), load (32),
// perturbation (33), 20 kHz, switching-edge inverter with dead time, 12-bit ADC) with the linked
// firmware application, no file output. Prints the real-time factor (emulated s per wall s).
// Not a ctest test: performance figures come from running this target. Usage: kUsage below.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "hal/hal.h"
#include "sim/exit_codes.h"
#include "sim/runner.h"

namespace {

namespace exit_code = hinf::sim::exit_code;

const char* kUsage =
    "usage:\n"
    "  hil_bench [scenario.toml] [repetitions] [design] [angle]\n"
    "        the scenario (default config/scenarios/fig4_hinf_nominal.toml) with the linked firmware\n"
    "        application, no file output, `repetitions` times (default 3); design and angle source\n"
    "        override the scenario's (design name, true|estimated)\n"
    "  hil_bench --emulator-only [repetitions]\n"
    "        the emulator alone: 10 s, 20 kHz, dead time, ADC noise, a trivial ISR (rotating 4 V\n"
    "        vector at 25 Hz)\n"
    "  hil_bench --help\n"
    "Prints the real-time factor (emulated s per wall-clock s and per CPU s) of each run and the best.\n"
    "exit status: 0 ok; 1 internal error; 2 usage or input error; 3 the run failed (as hil).\n";

[[noreturn]] void usage_error(const std::string& msg) {
  std::fprintf(stderr, "hil_bench: %s\n%s", msg.c_str(), kUsage);
  std::exit(exit_code::usage);
}

int parse_reps(const char* v) {
  char* end = nullptr;
  const long n = std::strtol(v, &end, 10);
  if (!end || *end || n < 1 || n > 1000) usage_error(std::string("repetitions: expected an integer 1..1000, got '") + v + "'");
  return static_cast<int>(n);
}

int emulator_only(int reps) {
  namespace fs = std::filesystem;
  using namespace hinf::sim;
  EmulatorConfig cfg;
  cfg.board = load_board((fs::path(HINF_SOURCE_DIR) / "config" / "boards" / "nucleo_g431rb_ihm07m1.toml").string());
  const Motor m = load_motor((fs::path(HINF_SOURCE_DIR) / "config" / "motors" / "table1_L3m59.toml").string());
  cfg.motor = PlantParams{m.R_ohm, m.L_H, m.phi_Wb, m.J_kgm2, m.F_Nms, m.KT_NmPerA, m.pole_pairs};
  cfg.v_source_V = 48;
  cfg.adc_noise_A_rms = 1e-3;
  double best = 0;
  for (int r = 0; r < reps; ++r) {
    Emulator emu(cfg);
    const double arr = emu.arr();
    unsigned long n = 0;
    emu.isr = [&]() {
      const double th = 2 * M_PI * 25.0 * emu.Ts_s() * static_cast<double>(n++);
      std::uint16_t c[3];
      for (int k = 0; k < 3; ++k) c[k] = static_cast<std::uint16_t>((0.5 + 4.0 / 48.0 * std::cos(th - 2 * M_PI * k / 3)) * arr + 0.5);
      hinf::hal::pwm_write_compare({c[0], c[1], c[2]});
    };
    emu.inputs = [](double t) {
      PeriodInputs in;
      in.load_Nm = 2e-3 * std::sin(10 * M_PI * t);
      return in;
    };
    hinf::hal::gates_enable();
    const auto t0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    emu.run_for(10.0);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    std::printf("emulator only, run %d: 10 s emulated in %.3f s wall (%.3f s CPU): real-time factor %.1f wall, %.1f CPU\n", r + 1,
                wall, cpu, 10.0 / wall, 10.0 / cpu);
    if (10.0 / cpu > best) best = 10.0 / cpu;
  }
  std::printf("hil_bench --emulator-only: best real-time factor %.1f x per CPU second\n", best);
  return exit_code::ok;
}
}  // namespace

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  const std::vector<std::string> args(argv + 1, argv + argc);
  for (const std::string& a : args) {
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return exit_code::ok;
    }
  }
  if (!args.empty() && args[0] == "--emulator-only") {
    if (args.size() > 2) usage_error("--emulator-only: unexpected argument '" + args[2] + "'");
    try {
      return emulator_only(args.size() > 1 ? parse_reps(args[1].c_str()) : 3);
    } catch (const hinf::sim::ConfigError& e) {
      std::fprintf(stderr, "hil_bench: error: %s\n", e.what());
      return exit_code::usage;
    }
  }
  if (args.size() > 4) usage_error("unexpected argument '" + args[4] + "'");
  for (const std::string& a : args) {
    if (!a.empty() && a[0] == '-') usage_error("unknown option '" + a + "'");
  }
  const std::string file =
      !args.empty() ? args[0] : (fs::path(HINF_SOURCE_DIR) / "config" / "scenarios" / "fig4_hinf_nominal.toml").string();
  const int reps = args.size() > 1 ? parse_reps(args[1].c_str()) : 3;
  try {
    const hinf::sim::Scenario sc = hinf::sim::load_scenario(file);
    hinf::sim::RunOptions opt;
    opt.plot = false;
    if (args.size() > 2) opt.design = args[2];
    if (args.size() > 3) opt.angle = args[3];
    const hinf::sim::AppHooks app{&hinf::app::init, &hinf::app::isr_adc_eoc, &hinf::app::background};
    double best = 0, best_cpu = 0;
    for (int r = 0; r < reps; ++r) {
      const hinf::sim::Metrics m = hinf::sim::run_scenario(sc, opt, app);
      const double rtf_cpu = m.cpu_s > 0 ? m.duration_s / m.cpu_s : 0;
      std::printf("run %d: %.3f s emulated in %.3f s wall (%.3f s CPU): real-time factor %.1f wall, %.1f CPU (controller %s)\n",
                  r + 1, m.duration_s, m.wall_s, m.cpu_s, m.real_time_factor, rtf_cpu, m.controller.c_str());
      if (m.real_time_factor > best) best = m.real_time_factor;
      if (rtf_cpu > best_cpu) best_cpu = rtf_cpu;
    }
    std::printf("hil_bench: %s: best real-time factor %.1f x wall, %.1f x per CPU second (budget >= 100 x on one core)\n",
                sc.name.c_str(), best, best_cpu);
  } catch (const hinf::sim::ConfigError& e) {
    std::fprintf(stderr, "hil_bench: error: %s\n", e.what());
    return exit_code::usage;
  } catch (const hinf::sim::SimError& e) {
    std::fprintf(stderr, "hil_bench: run stopped: %s\n", e.what());
    return exit_code::run_failed;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hil_bench: internal error: %s\n", e.what());
    return exit_code::internal;
  }
  return exit_code::ok;
}
