// `hil identify`: the linked firmware's identification (`identify <pole_pairs>`, firmware/app/
// identify.h) run against the emulated plant, its results parsed, and the motor file written in
// the format of config/motors/ (read back through tools/config's schema before it is kept).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sim/runner.h"

namespace hinf::sim {

struct IdentifyOptions {
  std::string motor_file;  // the emulated plant (config/motors format)
  std::string board_file;  // default: the board compiled into the firmware's default, config/boards/nucleo_g431rb_ihm07m1.toml
  int pole_pairs = 1;      // given to the firmware (the user's count)
  double noise_A_rms = 1e-3;  // ADC current noise, as in the scenarios' [measurement] noise_A_rms
  std::uint64_t seed = 1;
  double theta0_rad = 0;    // initial rotor angle (mechanical)
  double max_s = 120;       // emulated-time limit
  bool locked_rotor = false;  // the rotor held (a test of the plausibility checks)
};

struct IdentifyResult {
  bool ok = false;
  std::string error;               // the firmware's `err identify: ...` line, or why the run stopped
  std::vector<std::string> lines;  // every console line the firmware wrote
  double R_ohm = 0, dR_ohm = 0, v0_V = 0, Ld_H = 0, dLd_H = 0, Lq_H = 0, dLq_H = 0, phi_Wb = 0, dphi_Wb = 0;
  double J_kgm2 = 0, dJ_kgm2 = 0, F_Nms = 0, dF_Nms = 0;
  int pole_pairs = 0;
  bool salient = false;
  double t_s = 0;  // emulated time the identification took
};

// Throws ConfigError for a bad motor or board file.
IdentifyResult identify_on_emulator(const IdentifyOptions& opt, const AppHooks& app);

// The motor file text (config/motors format) for an identification; L_H is the mean of Ld and Lq.
std::string identified_motor_toml(const IdentifyResult& r, const std::string& name, const std::string& plant_file);

}  // namespace hinf::sim
