// hil_bench: emulator speed on the 10 s paper scenario (Fig. 4 set-up: reference (31), load (32),
// perturbation (33), 20 kHz, switching-edge inverter with dead time, 12-bit ADC) with the linked
// firmware application, no file output. Prints the real-time factor (emulated s per wall s).
// Not a ctest test: performance figures come from running this target.
//   hil_bench [scenario.toml] [repetitions] [design] [angle]
//                                             the scenario with the linked firmware application
//                                             (design and angle source: the scenario's by default)
//   hil_bench --emulator-only [repetitions]   the emulator alone: 10 s, 20 kHz, dead time, ADC,
//                                             a trivial ISR (rotating 4 V vector at 25 Hz)
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "hal/hal.h"
#include "sim/runner.h"

namespace {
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
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  if (argc > 1 && std::string(argv[1]) == "--emulator-only") return emulator_only(argc > 2 ? std::atoi(argv[2]) : 3);
  const std::string file = argc > 1 ? argv[1] : (fs::path(HINF_SOURCE_DIR) / "config" / "scenarios" / "fig4_hinf_nominal.toml").string();
  const int reps = argc > 2 ? std::atoi(argv[2]) : 3;
  try {
    const hinf::sim::Scenario sc = hinf::sim::load_scenario(file);
    hinf::sim::RunOptions opt;
    opt.plot = false;
    if (argc > 3) opt.design = argv[3];
    if (argc > 4) opt.angle = argv[4];
    const hinf::sim::AppHooks app{&hinf::app::init, &hinf::app::isr_adc_eoc, &hinf::app::background};
    double best = 0, best_cpu = 0;
    for (int r = 0; r < (reps > 0 ? reps : 1); ++r) {
      const hinf::sim::Metrics m = hinf::sim::run_scenario(sc, opt, app);
      const double rtf_cpu = m.cpu_s > 0 ? m.duration_s / m.cpu_s : 0;
      std::printf("run %d: %.3f s emulated in %.3f s wall (%.3f s CPU): real-time factor %.1f wall, %.1f CPU (controller %s)\n",
                  r + 1, m.duration_s, m.wall_s, m.cpu_s, m.real_time_factor, rtf_cpu, m.controller.c_str());
      if (m.real_time_factor > best) best = m.real_time_factor;
      if (rtf_cpu > best_cpu) best_cpu = rtf_cpu;
    }
    std::printf("hil_bench: %s: best real-time factor %.1f x wall, %.1f x per CPU second (budget >= 100 x on one core)\n",
                sc.name.c_str(), best, best_cpu);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hil_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
