// Scenario + command line -> one run (see run_plan.h).
#include "run_plan.h"

#include <algorithm>
#include <filesystem>

#include "config/schemas.h"

namespace hinf::sim {

namespace fs = std::filesystem;

std::string design_motor_file(const std::string& design, const Scenario& sc) {
  std::string table;
  if (design == "paper" || design == "paper_without_hinf") table = "paper_20k";
  else if (design == "robust" || design == "robust_adapt") table = design;
  else return "";
  const fs::path f = fs::path(sc.file).parent_path() / ".." / "designs" / (table + ".toml");
  if (!fs::exists(f)) return "";
  return hinf::config::Document(f.string(), hinf::config::design_schema()).table("design").path("motor");
}

RunPlan plan_run(const Scenario& sc_in, const RunOptions& opt) {
  RunPlan p;
  p.sc = sc_in;
  p.design = opt.design.empty() ? sc_in.design : opt.design;
  // the plant is the motor the design's gain table was made for (the scenario's motor for a design
  // without a table, or when --motor says otherwise)
  const std::string table_motor = design_motor_file(p.design, sc_in);
  const std::string motor_file = !opt.motor_file.empty() ? opt.motor_file : table_motor;
  if (!motor_file.empty() && fs::path(motor_file).lexically_normal() != fs::path(p.sc.motor_file).lexically_normal()) {
    p.sc.motor_file = motor_file;
    p.sc.motor = load_motor(motor_file);
  }
  check_board_matches_firmware(p.sc.board);
  p.motor_source = !opt.motor_file.empty() ? "--motor" : (!table_motor.empty() ? "design table" : "scenario");
  p.angle_source = opt.angle.empty() ? p.sc.angle_source : opt.angle;
  if (p.angle_source != "true" && p.angle_source != "estimated") {
    throw ConfigError("--angle: expected 'true' or 'estimated', got '" + p.angle_source + "'");
  }
  p.duration_s = opt.duration_s > 0 ? opt.duration_s : p.sc.duration_s;
  p.decimation = opt.decimation > 0 ? opt.decimation : p.sc.decimation;
  p.settle_time_s = std::min(p.sc.settle_time_s, 0.5 * p.duration_s);
  return p;
}

EmulatorConfig emulator_config(const Scenario& sc) {
  EmulatorConfig cfg;
  cfg.board = sc.board;
  const Motor& mo = sc.motor;
  cfg.motor = PlantParams{mo.R_ohm, mo.L_H, mo.phi_Wb, mo.J_kgm2, mo.F_Nms, mo.KT_NmPerA, mo.pole_pairs};
  cfg.dead_time_enabled = sc.dead_time_enabled;
  // 0: the board's i_trip_A; < 0: no hardware break (the board has none, or the scenario disables it)
  cfg.i_trip_A = sc.break_comparator && sc.board.hardware_overcurrent ? 0.0 : -1.0;
  cfg.bus = sc.bus;
  cfg.v_source_V = sc.v_source_V;
  cfg.r_source_ohm = sc.r_source_ohm;
  cfg.c_bus_F = sc.c_bus_F;
  cfg.source_sinks = sc.source_sinks;
  cfg.adc_bus_noise_V_rms = sc.bus_noise_V_rms;
  cfg.adc_noise_A_rms = sc.noise_A_rms;
  cfg.adc_offset_A = sc.offset_A;
  cfg.adc_gain_error = sc.gain_error;
  cfg.seed = sc.seed;
  cfg.dead_zone_V = sc.dead_zone_V;
  cfg.dead_zone_kind = sc.dead_zone_kind;
  cfg.theta0_rad = sc.theta0_rad;
  cfg.omega0_rad_s = sc.omega0_rad_s;
  return cfg;
}

}  // namespace hinf::sim
