// Configuration files of the emulator: board, motor, scenario (TOML). Every file kind has one
// schema and one loader (tools/config): unknown keys, missing required keys, wrong types and
// values out of range raise ConfigError naming file, line and key, the same in every program.
#pragma once

#include <cmath>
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
enum class RefProfile { paper31, constant, zero, segments };
enum class SpeedUnit { rpm, rad_s };
enum class LoadKind { constant, step, ramp, sine, speed_proportional };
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

// [[load]] entries: the scenario's load torque is their sum (opposing when positive).
struct LoadTerm {
  LoadKind kind = LoadKind::constant;
  double value_Nm = 0;      // constant, step, ramp (the value reached)
  double t_s = 0;           // step time, ramp start
  double duration_s = 0;    // ramp rise time
  double amplitude_Nm = 0;  // sine: amplitude_Nm sin(2 pi freq_Hz t)
  double freq_Hz = 0;
  double k_Nms = 0;         // speed_proportional: k_Nms omega (mechanical rad/s)
};

// [[segment]] entries of a profile = "segments" reference, in file order (speeds in ref_unit).
struct RefSegmentSpec {
  bool ramp = false;      // ramp to `to`, else hold for duration_s
  double duration_s = 0;  // hold
  double to = 0;          // ramp target, in ref_unit
  int line = 0;           // of the entry in the scenario file
};
// One ramp of a segment list as the firmware's speed-command planner executes it (rad/s): two
// smoothstep acceleration blends of T_b around a constant-acceleration part of T_lin (both whole
// PWM periods, rounded up as the planner does), peak acceleration a_peak so that the move ends
// exactly at w1. The firmware's `speed` command starts it (firmware_console.cpp, SpeedCommands).
struct RefMove {
  double t0_s;            // start
  double w0_rad_s, w1_rad_s;
  double T_b_s, T_lin_s, a_peak_rad_s2;
  int line;               // the [[segment]] it comes from
  double t_end_s() const { return t0_s + 2 * T_b_s + T_lin_s; }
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
  phase_short,         // two phase terminals (phase, phase2) tied through r_short_ohm, from t_s
  adc_drift,           // ADC channel reads + counts_per_s * (t - t_s) from t_s (an offset that drifts)
  encoder_glitch,      // the encoder reads + angle_deg (electrical) from t_s for duration_s
  encoder_loss,        // the encoder reading frozen from t_s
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
  int phase2 = 1;           // phase_short: the other phase
  double counts_per_s = 0;  // adc_drift
  double angle_deg = 0;     // encoder_glitch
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
  std::vector<std::string> params;    // "<name> <value>": sent as `set <name> <value>` before `run`
  std::string safe_state = "board";  // "board" (no command) | "gates_off" | "active_short": sent as `safe_state`
  // reference
  RefProfile ref_profile = RefProfile::paper31;
  SpeedUnit ref_unit = SpeedUnit::rpm;
  double ref_value = 0;  // constant profile, in ref_unit
  double ref_scale = 1;  // multiplies the profile (paper31 values)
  // segments profile: the limits of every ramp (ref_unit/s, ref_unit/s^2), the segments, and
  // their ramps as the firmware plans them (built by load_scenario with the board's PWM rate)
  double accel_max = 0, jerk_max = 0;
  std::vector<RefSegmentSpec> segments;
  std::vector<RefMove> moves;
  // load torque: the sum of the terms
  std::vector<LoadTerm> loads;
  // measurement
  Perturbation perturbation = Perturbation::none;
  double snr_dB = 0, signal_rms_A = 0;  // noise std = signal_rms_A / 10^(snr_dB/20) when snr_dB set
  bool snr_set = false;
  double noise_A_rms = 0, offset_A = 0, gain_error = 0;
  double bus_noise_V_rms = 0;  // noise of the bus-voltage sample (0: none, no draw from the generator)
  // inverter
  double dead_zone_V = 0;
  DeadZoneKind dead_zone_kind = DeadZoneKind::dead_zone;
  bool dead_time_enabled = true;
  bool break_comparator = true;  // false: the board's hardware overcurrent break is absent (fault tests)
  // bus
  BusModel bus = BusModel::ideal;
  double v_source_V = 0, r_source_ohm = 0, c_bus_F = 0;
  bool source_sinks = true;  // rc: false = the source cannot take current back (regeneration charges c_bus_F only)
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
  // [target]: the project's own target (NaN = none); for one design / angle source ("" = every)
  double target_max_speed_err_rpm, target_max_abs_angle_err_rad, target_max_voltage_limited_pct;
  std::string target_design, target_angle_source, target_text;
  bool has_target() const;
  bool target_applies(const std::string& design, const std::string& angle_source) const;
};
Scenario load_scenario(const std::string& path);

// rad/s per unit of a profile's numbers.
inline double rad_s_per_unit(SpeedUnit u) { return u == SpeedUnit::rpm ? 2.0 * M_PI / 60.0 : 1.0; }

// Speed reference of the scenario in rad/s (mechanical) and its time derivative.
struct RefSample {
  double omega_rad_s;
  double domega_rad_s2;
};
RefSample reference(const Scenario& s, double t_s);
// The paper's piecewise-linear profile (31), in the profile's own unit (rpm or rad/s).
RefSample paper31(double t_s);

// The ramps of a segment list (RefMove) for a PWM rate; throws ConfigError naming the segment
// whose ramp the firmware's formats cannot plan.
std::vector<RefMove> plan_segments(const Scenario& s, double f_pwm_Hz);

// The time-dependent load terms at t (constant, step, ramp, sine), N m.
double load_torque_Nm(const Scenario& s, double t_s);
// The sum of the speed_proportional terms' k_Nms (the load adds k omega), N m s.
double load_speed_coefficient_Nms(const Scenario& s);
// Relative factor (1 + ...) of a parameter at time t (product of all variations of it).
double variation_factor(const Scenario& s, VarParam p, double t_s);

}  // namespace hinf::sim
