// Configuration files of the emulator: board, motor, scenario (TOML). Every file kind has one
// schema and one loader (tools/config): unknown keys, missing required keys, wrong types and
// values out of range raise ConfigError naming file, line and key, the same in every program.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "config/board.h"
#include "config/motor.h"
#include "config/reader.h"

namespace hinf::sim {

using ConfigError = hinf::config::ConfigError;

// config/boards/*.toml and config/motors/*.toml (tools/config: the loaders the firmware's
// header generator and the gain tool use too).
using Board = hinf::config::Board;
using Motor = hinf::config::Motor;
using hinf::config::load_board;
using hinf::config::load_motor;

// Throws ConfigError if `b` differs from the constants compiled into the firmware
// (generated/board/board_config.h): firmware and emulator must agree on scaling.
void check_board_matches_firmware(const Board& b);

// ---- scenario -------------------------------------------------------------------------
enum class RefProfile { paper31, constant, zero };
enum class SpeedUnit { rpm, rad_s };
enum class LoadKind { none, constant, sine, step };
enum class Perturbation { none, eq33, eq34 };
enum class DeadZoneKind { dead_zone, backlash };
enum class BusModel { ideal, rc };
enum class VarParam { R_ohm, L_H, F_Nms };
enum class VarShape { exp_rise, sine, step };

struct Variation {
  VarParam param;
  VarShape shape;
  double amplitude = 0;  // relative: +0.4 = +40 %
  double tau_s = 1.0;    // exp_rise: p(t) = p0 (1 + a (1 - exp(-(t - t0)/tau))) for t >= t0
  double freq_Hz = 1.0;  // sine: p(t) = p0 (1 + a sin(2 pi f (t - t0))) for t >= t0
  double t0_s = 0.0;     // step: p(t) = p0 (1 + a) for t >= t0
};

// [[fault]] entries: fault injection (host_sim/README.md, "Fault injection").
enum class FaultKind {
  phase_short_to_bus,  // phase terminal to +bus ("plus") or ground ("minus") through r_short_ohm, from t_s
  open_phase,          // phase disconnected from t_s (current forced to 0, terminal floats)
  bus_sag,             // source voltage to value_V (< source) at t_s, step or ramp_s, optional duration_s
  bus_surge,           // same, value_V > source
  locked_rotor,        // rotor held (omega = 0) from t_s, optional duration_s
  load_step,           // extra load torque value_Nm from t_s, optional duration_s
  adc_stuck,           // ADC channel reads `counts` from t_s
  adc_offset,          // ADC channel reads + `counts` from t_s
  table_corrupt,       // the firmware is told to flip a bit of its gain-table header copy before its boot check
  main_loop_hang,      // the firmware's main loop (background) is no longer called from t_s (watchdog)
  command_timeout,     // the host sends `keepalive keepalive_ms` and pings until t_s, then stops
};
enum class AdcChannel { i_a = 0, i_b = 1, i_c = 2, v_bus = 3 };
struct FaultSpec {
  FaultKind kind = FaultKind::open_phase;
  std::string kind_name;
  int line = 0;             // line of the [[fault]] entry in the scenario file
  double t_s = 0;           // injection time (table_corrupt: boot, 0)
  int phase = 0;            // 0..2 = a, b, c
  bool rail_plus = true;    // short to +bus (true) or ground
  double r_short_ohm = 0;   // short resistance
  double value_V = 0;       // bus_sag / bus_surge target
  double ramp_s = 0;        // 0 = step
  double duration_s = 0;    // 0 = until the end of the run
  double value_Nm = 0;      // load_step
  AdcChannel channel = AdcChannel::i_a;
  int counts = 0;           // adc_stuck value / adc_offset offset
  int header_word = 3;      // table_corrupt: 0 format_version, 1 sample_period_ns, 2 flags, 3 crc32
  int bit = 0;              // table_corrupt bit 0..31
  int keepalive_ms = 0;     // command_timeout
};

struct Scenario {
  std::string file;
  std::string name, description;
  int figure = 0;  // paper figure number, 0 = none
  double duration_s = 0;
  std::string motor_file, board_file;
  Motor motor;
  Board board;
  std::string design = "paper";
  std::string angle_source = "estimated";  // "estimated" | "true"
  std::uint64_t seed = 1;
  // reference
  RefProfile ref_profile = RefProfile::paper31;
  SpeedUnit ref_unit = SpeedUnit::rpm;
  double ref_value = 0;  // constant profile, in ref_unit
  double ref_scale = 1;  // multiplies the profile (paper31 values)
  // load torque
  LoadKind load = LoadKind::none;
  double load_amplitude_Nm = 0, load_freq_Hz = 0, load_value_Nm = 0, load_step_t_s = 0;
  // measurement
  Perturbation perturbation = Perturbation::none;
  double snr_dB = 0, signal_rms_A = 0;  // noise std = signal_rms_A / 10^(snr_dB/20) when snr_dB set
  bool snr_set = false;
  double noise_A_rms = 0, offset_A = 0, gain_error = 0;
  // inverter
  double dead_zone_V = 0;
  DeadZoneKind dead_zone_kind = DeadZoneKind::dead_zone;
  bool dead_time_enabled = true;
  bool break_comparator = true;  // false: the board's hardware overcurrent break is absent (fault tests)
  // bus
  BusModel bus = BusModel::ideal;
  double v_source_V = 0, r_source_ohm = 0, c_bus_F = 0;
  // initial state
  double theta0_rad = 0, omega0_rad_s = 0;
  // variations
  std::vector<Variation> variations;
  // fault injection
  std::vector<FaultSpec> faults;
  // [expect] fault: the fault(s) the run may end in (sim/fault_names.h; a list: any of them),
  // {"none"} by default
  std::vector<std::string> expect_faults = {"none"};
  // output
  int decimation = 20;
  double settle_time_s = 0.5;
  // the paper's reported values for the report (NaN = not reported)
  double paper_max_abs_id_A, paper_max_abs_iq_err_A, paper_max_speed_err_rpm;
  std::string paper_text;
};
Scenario load_scenario(const std::string& path);

// Speed reference of the scenario in rad/s (mechanical) and its time derivative.
struct RefSample {
  double omega_rad_s;
  double domega_rad_s2;
};
RefSample reference(const Scenario& s, double t_s);
// The paper's piecewise-linear profile (31), in the profile's own unit (rpm or rad/s).
RefSample paper31(double t_s);

double load_torque_Nm(const Scenario& s, double t_s);
// Relative factor (1 + ...) of a parameter at time t (product of all variations of it).
double variation_factor(const Scenario& s, VarParam p, double t_s);

}  // namespace hinf::sim
