// `hil identify` (sim/identify.h).
#include "sim/identify.h"

#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <sstream>

#include "hal_host/registers.h"
#include "sim/config.h"
#include "sim/emulator.h"

namespace hinf::sim {

namespace {

// "identify result <key> <value> +- <u>" -> key, value, u
bool parse_result(const std::string& l, std::string& key, double& v, double& u) {
  std::istringstream is(l);
  std::string a, b, pm;
  if (!(is >> a >> b >> key >> v >> pm >> u) || a != "identify" || b != "result" || pm != "+-") return false;
  return true;
}

}  // namespace

IdentifyResult identify_on_emulator(const IdentifyOptions& opt, const AppHooks& app) {
  const Motor mo = load_motor(opt.motor_file);
  const Board board = load_board(opt.board_file);
  check_board_matches_firmware(board);
  EmulatorConfig cfg;
  cfg.board = board;
  cfg.motor = PlantParams{mo.R_ohm, mo.L_H, mo.phi_Wb, mo.J_kgm2, mo.F_Nms, mo.KT_NmPerA, mo.pole_pairs};
  cfg.dead_time_enabled = true;
  cfg.v_source_V = board.v_bus_nominal_V;
  cfg.adc_noise_A_rms = opt.noise_A_rms;
  cfg.seed = opt.seed;
  cfg.theta0_rad = opt.theta0_rad;
  if (opt.locked_rotor) cfg.mech = EmulatorConfig::Mech::locked;
  Emulator emu(cfg);  // resets the HAL registers
  emu.inputs = [](double) { return PeriodInputs{}; };
  emu.isr = [&app]() { app.isr(); };

  auto& regs = hal::host::regs();
  auto send = [&regs](const std::string& s) {
    for (char ch : s) regs.rx.push_back(static_cast<std::uint8_t>(ch));
    regs.rx.push_back('\n');
  };
  IdentifyResult r;
  std::string partial;
  bool finished = false;
  auto drain = [&]() {
    while (!regs.tx.empty()) {
      const char c = static_cast<char>(regs.tx.front());
      regs.tx.pop_front();
      if (c != '\n') {
        partial.push_back(c);
        continue;
      }
      const std::string l = partial;
      partial.clear();
      r.lines.push_back(l);
      std::string key;
      double v = 0, u = 0;
      if (parse_result(l, key, v, u)) {
        if (key == "R_ohm") r.R_ohm = v, r.dR_ohm = u;
        else if (key == "v0_V") r.v0_V = v;
        else if (key == "Ld_H") r.Ld_H = v, r.dLd_H = u;
        else if (key == "Lq_H") r.Lq_H = v, r.dLq_H = u;
        else if (key == "phi_Wb") r.phi_Wb = v, r.dphi_Wb = u;
        else if (key == "J_kgm2") r.J_kgm2 = v, r.dJ_kgm2 = u;
        else if (key == "F_Nms") r.F_Nms = v, r.dF_Nms = u;
      } else if (l.rfind("ok identify done", 0) == 0) {
        r.ok = true;
        r.salient = l.find(" salient") != std::string::npos && l.find("not salient") == std::string::npos;
        r.pole_pairs = std::atoi(l.c_str() + std::string("ok identify done pole_pairs ").size());
        finished = true;
      } else if (l.rfind("err", 0) == 0) {
        r.error = l;
        finished = true;
      }
    }
  };
  send("identify " + std::to_string(opt.pole_pairs));
  app.init();
  app.background();
  drain();
  const auto n_max = static_cast<std::uint64_t>(opt.max_s / emu.Ts_s());
  for (std::uint64_t k = 0; k < n_max && !finished; ++k) {
    emu.step_period();
    app.background();
    if (!regs.tx.empty()) drain();
  }
  r.t_s = emu.t_s();
  if (!finished) r.error = "the identification did not finish within " + std::to_string(opt.max_s) + " s of emulated time";
  if (r.ok) r.error.clear();
  return r;
}

std::string identified_motor_toml(const IdentifyResult& r, const std::string& name, const std::string& plant_file) {
  std::ostringstream o;
  o << std::setprecision(5);
  o << "# Identified by the firmware (`identify " << r.pole_pairs << "`, firmware/app/identify.h)";
  if (!plant_file.empty()) o << " on the emulated plant " << plant_file;
  o << ".\n# Uncertainties (the firmware's own estimates, statistical): R +- " << std::fabs(r.dR_ohm) << " ohm, Ld "
    << r.Ld_H << " +- " << std::fabs(r.dLd_H) << " H, Lq " << r.Lq_H << " +- " << std::fabs(r.dLq_H) << " H, phi +- "
    << std::fabs(r.dphi_Wb) << " Wb, J +- " << std::fabs(r.dJ_kgm2) << " kg m^2, F +- " << std::fabs(r.dF_Nms) << " N m s.\n";
  o << "# Inverter voltage error (intercept of the resistance fit): " << r.v0_V << " V at 1 A. "
    << (r.salient ? "SALIENT: Ld and Lq differ by more than 5 %; L_H is their mean (the designs assume a surface PMSM).\n"
                  : "Not salient: L_H is the mean of Ld and Lq.\n");
  o << "# KT_NmPerA is not measured: readers use 1.5 * pole_pairs * phi_Wb.\n";
  o << std::setprecision(6);
  o << "[motor]\nname = \"" << name << "\"\n";
  o << "R_ohm = " << r.R_ohm << "\n";
  o << "L_H = " << 0.5 * (r.Ld_H + r.Lq_H) << "\n";
  o << "phi_Wb = " << r.phi_Wb << "\n";
  o << "pole_pairs = " << r.pole_pairs << "\n";
  o << "F_Nms = " << r.F_Nms << "\n";
  o << "J_kgm2 = " << r.J_kgm2 << "\n";
  return o.str();
}

}  // namespace hinf::sim
