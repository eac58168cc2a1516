// Scenario files (TOML) against the scenario schema of tools/config; the cross-checks between
// keys (and against the motor and the board) are here.
#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <limits>
#include <sstream>
#include <utility>

#include "board/board_config.h"
#include "config/schemas.h"
#include "sim/config.h"
#include "sim/fault_names.h"

namespace hinf::sim {
namespace {

using hinf::config::fmt;
using hinf::config::Table;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The enum value of a choice key (the schema has checked the spelling).
template <typename E>
E pick(const Table& t, const std::string& key, std::initializer_list<std::pair<const char*, E>> values) {
  const std::string v = t.text(key);
  for (const auto& [name, e] : values) {
    if (v == name) return e;
  }
  throw std::logic_error("config: '" + v + "' of " + t.key_name(key) + " has no enum value");
}

// One [[fault]] entry (its keys are checked by the schema for its kind).
FaultSpec parse_fault(const Table& f, const Scenario& sc) {
  FaultSpec x;
  x.kind_name = f.text("kind");
  x.kind = pick<FaultKind>(f, "kind",
                           {{"phase_short_to_bus", FaultKind::phase_short_to_bus}, {"open_phase", FaultKind::open_phase},
                            {"bus_sag", FaultKind::bus_sag}, {"bus_surge", FaultKind::bus_surge},
                            {"locked_rotor", FaultKind::locked_rotor}, {"load_step", FaultKind::load_step},
                            {"adc_stuck", FaultKind::adc_stuck}, {"adc_offset", FaultKind::adc_offset},
                            {"table_corrupt", FaultKind::table_corrupt}, {"main_loop_hang", FaultKind::main_loop_hang},
                            {"command_timeout", FaultKind::command_timeout}, {"phase_short", FaultKind::phase_short},
                            {"adc_drift", FaultKind::adc_drift}, {"encoder_glitch", FaultKind::encoder_glitch},
                            {"encoder_loss", FaultKind::encoder_loss}});
  x.line = f.line("kind");
  if (x.kind != FaultKind::table_corrupt) {
    x.t_s = f.number("t_s");
    if (x.t_s >= sc.duration_s) f.fail("t_s", "must be before the end of the run (scenario.duration_s = " + fmt(sc.duration_s) + " s)");
  }
  const auto full = static_cast<std::int64_t>(sc.board.adc_full_scale());
  switch (x.kind) {
    case FaultKind::phase_short_to_bus:
      x.phase = pick<int>(f, "phase", {{"a", 0}, {"b", 1}, {"c", 2}});
      x.rail_plus = f.text("rail") == "plus";
      x.r_short_ohm = f.number("r_short_ohm");
      // the model holds the terminal at the rail while its leg is off: valid for R_short << R
      if (x.r_short_ohm > 0.25 * sc.motor.R_ohm) {
        f.fail("r_short_ohm", "must be <= R_ohm / 4 of the motor (a small resistance: the model holds the terminal at the rail)");
      }
      break;
    case FaultKind::open_phase:
      x.phase = pick<int>(f, "phase", {{"a", 0}, {"b", 1}, {"c", 2}});
      break;
    case FaultKind::bus_sag:
    case FaultKind::bus_surge: {
      x.value_V = f.number("value_V");
      x.ramp_s = f.number("ramp_s");
      x.duration_s = f.number("duration_s");
      const bool sag = x.kind == FaultKind::bus_sag;
      if (sag && !(x.value_V < sc.v_source_V)) f.fail("value_V", "a sag must go below the source voltage " + fmt(sc.v_source_V) + " V");
      if (!sag && !(x.value_V > sc.v_source_V)) f.fail("value_V", "a surge must go above the source voltage " + fmt(sc.v_source_V) + " V");
      const double v_fs = sc.board.adc_vref_V / sc.board.bus_divider;
      if (x.value_V > v_fs) f.fail("value_V", "above the bus sensing range " + fmt(v_fs) + " V");
      break;
    }
    case FaultKind::locked_rotor:
      x.duration_s = f.number("duration_s");
      break;
    case FaultKind::load_step:
      x.value_Nm = f.number("value_Nm");
      x.duration_s = f.number("duration_s");
      break;
    case FaultKind::adc_stuck:
    case FaultKind::adc_offset: {
      x.channel = pick<AdcChannel>(f, "channel", {{"i_a", AdcChannel::i_a}, {"i_b", AdcChannel::i_b}, {"i_c", AdcChannel::i_c}, {"v_bus", AdcChannel::v_bus}});
      const std::int64_t c = f.integer("counts");
      if (x.kind == FaultKind::adc_stuck && (c < 0 || c > full)) f.fail("counts", "must be 0.." + std::to_string(full) + " (the board's ADC full scale)");
      if (x.kind == FaultKind::adc_offset && (c < -full || c > full)) f.fail("counts", "must be within +-" + std::to_string(full) + " (the board's ADC full scale)");
      x.counts = static_cast<int>(c);
      break;
    }
    case FaultKind::table_corrupt:
      x.header_word = static_cast<int>(f.integer("header_word"));
      x.bit = static_cast<int>(f.integer("bit"));
      break;
    case FaultKind::main_loop_hang:
      break;
    case FaultKind::command_timeout:
      x.keepalive_ms = static_cast<int>(f.integer("keepalive_ms"));
      break;
    case FaultKind::phase_short:
      x.phase = pick<int>(f, "phase", {{"a", 0}, {"b", 1}, {"c", 2}});
      x.phase2 = pick<int>(f, "phase2", {{"a", 0}, {"b", 1}, {"c", 2}});
      if (x.phase2 == x.phase) f.fail("phase2", "must differ from phase");
      x.r_short_ohm = f.number("r_short_ohm");
      break;
    case FaultKind::adc_drift:
      x.channel = pick<AdcChannel>(f, "channel", {{"i_a", AdcChannel::i_a}, {"i_b", AdcChannel::i_b}, {"i_c", AdcChannel::i_c}, {"v_bus", AdcChannel::v_bus}});
      x.counts_per_s = f.number("counts_per_s");
      break;
    case FaultKind::encoder_glitch:
      x.angle_deg = f.number("angle_deg");
      x.duration_s = f.number("duration_s");
      break;
    case FaultKind::encoder_loss:
      break;
  }
  if ((x.kind == FaultKind::encoder_glitch || x.kind == FaultKind::encoder_loss) && sc.angle_source != "true") {
    f.fail("kind", "an encoder fault needs scenario.angle_source = \"true\" (the sensorless drive reads no encoder)");
  }
  return x;
}

}  // namespace

void check_board_matches_firmware(const Board& b) {
  namespace fw = hinf::board;
  std::ostringstream os;
  auto cmp = [&](const char* key, double file_v, double fw_v) {
    if (std::fabs(file_v - fw_v) > 1e-12 * std::max(1.0, std::fabs(fw_v))) {
      os << "\n  " << key << ": file " << file_v << ", firmware " << fw_v;
    }
  };
  if (b.name != fw::kName) os << "\n  board.name: file '" << b.name << "', firmware '" << fw::kName << "'";
  cmp("timer.f_timer_Hz", b.f_timer_Hz, fw::f_timer_Hz);
  cmp("timer.f_pwm_Hz", b.f_pwm_Hz, fw::f_pwm_Hz);
  cmp("timer.dead_time_ns", b.dead_time_ns, fw::dead_time_ns);
  if (b.update_at_peak != fw::pwm_update_at_peak)
    os << "\n  timer.update_event: file '" << (b.update_at_peak ? "peak" : "valley") << "', firmware '"
       << (fw::pwm_update_at_peak ? "peak" : "valley") << "'";
  cmp("adc.bits", b.adc_bits, fw::adc_bits);
  cmp("adc.vref_V", b.adc_vref_V, fw::adc_vref_V);
  cmp("adc.conversion_delay_ns", b.adc_conversion_delay_ns, fw::adc_conversion_delay_ns);
  cmp("current_sense.shunt_ohm", b.shunt_ohm, fw::shunt_ohm);
  cmp("current_sense.amp_gain", b.amp_gain, fw::amp_gain);
  cmp("current_sense.amp_offset_V", b.amp_offset_V, fw::amp_offset_V);
  cmp("bus_sense.divider", b.bus_divider, fw::bus_divider);
  cmp("limits.v_bus_nominal_V", b.v_bus_nominal_V, fw::v_bus_nominal_V);
  cmp("limits.v_bus_max_V", b.v_bus_max_V, fw::v_bus_max_V);
  cmp("limits.v_bus_min_V", b.v_bus_min_V, fw::v_bus_min_V);
  cmp("limits.i_trip_A", b.i_trip_A, fw::i_trip_A);
  cmp("limits.i_max_A", b.i_max_A, fw::i_max_A);
  auto cmp_flag = [&](const char* key, bool file_v, bool fw_v) {
    if (file_v != fw_v) os << "\n  " << key << ": file " << (file_v ? "true" : "false") << ", firmware " << (fw_v ? "true" : "false");
  };
  cmp_flag("protection.hardware_overcurrent", b.hardware_overcurrent, fw::hardware_overcurrent);
  cmp_flag("protection.run_without_hardware_overcurrent", b.run_without_hardware_overcurrent, fw::run_without_hardware_overcurrent);
  cmp("protection.speed_max_rpm", b.speed_max_rpm, fw::speed_max_rpm);
  cmp("protection.overspeed_rpm", b.overspeed_rpm, fw::overspeed_rpm);
  cmp_flag("protection.safe_state (active_short)", b.safe_state_active_short, fw::safe_state_active_short);
  cmp("protection.regen_limit_start_V", b.regen_limit_start_V, fw::regen_limit_start_V);
  cmp("protection.regen_limit_full_V", b.regen_limit_full_V, fw::regen_limit_full_V);
  if (!os.str().empty()) {
    throw ConfigError(b.file + ": board file differs from the board compiled into the firmware (rebuild with -DHINF_BOARD=" +
                      b.file + "):" + os.str());
  }
}

Scenario load_scenario(const std::string& path) {
  const hinf::config::Document doc(path, hinf::config::scenario_schema());
  Scenario sc;
  sc.file = path;
  const Table s = doc.table("scenario");
  sc.name = s.text("name");
  sc.description = s.text("description");
  sc.figure = static_cast<int>(s.integer("figure"));
  sc.duration_s = s.number("duration_s");
  sc.motor_file = s.path("motor");
  sc.board_file = s.path("board");
  sc.motor = load_motor(sc.motor_file);
  sc.board = load_board(sc.board_file);
  sc.design = s.text("design");
  sc.angle_source = s.text("angle_source");
  sc.seed = static_cast<std::uint64_t>(s.integer("seed"));
  sc.safe_state = s.text("safe_state");
  if (s.has("set")) {
    sc.params = s.texts("set");
    for (const std::string& p : sc.params) {
      const std::size_t sp = p.find(' ');
      if (p.empty() || sp == 0 || sp == std::string::npos || p.find_first_not_of(' ', sp) == std::string::npos) {
        s.fail("set", "'" + p + "' is not \"<name> <value>\"");
      }
    }
  }

  const Table r = doc.table("reference");
  sc.ref_profile = pick<RefProfile>(r, "profile", {{"paper31", RefProfile::paper31}, {"constant", RefProfile::constant},
                                                   {"zero", RefProfile::zero}, {"segments", RefProfile::segments}});
  sc.ref_unit = pick<SpeedUnit>(r, "unit", {{"rpm", SpeedUnit::rpm}, {"rad/s", SpeedUnit::rad_s}});
  if (sc.ref_profile == RefProfile::constant && !r.has("value")) r.fail("value", "missing (required for profile = 'constant')");
  sc.ref_value = r.has("value") ? r.number("value") : 0.0;
  sc.ref_scale = r.number("scale");
  const std::vector<Table> segs = doc.tables("segment");
  if (sc.ref_profile == RefProfile::segments) {
    for (const char* k : {"accel_max", "jerk_max"}) {
      if (!r.has(k)) r.fail(k, "missing (required for profile = 'segments')");
    }
    for (const char* k : {"value", "scale"}) {
      if (r.has(k)) r.fail(k, "not with profile = 'segments' (the [[segment]] entries give the speeds)");
    }
    if (segs.empty()) r.fail("profile", "'segments' needs at least one [[segment]] entry");
    sc.accel_max = r.number("accel_max");
    sc.jerk_max = r.number("jerk_max");
    // what the firmware's `limits` takes (its Q formats: a_max <= 524287 rad/s^2, j_max <=
    // 8388607 rad/s^3) and its planner's slope per period (a Ts in 2^-32 rad/s, an int32: < 0.5 rad/s)
    const double u = rad_s_per_unit(sc.ref_unit), a = sc.accel_max * u, f = sc.board.f_pwm_Hz;
    if (a > 524287.0 || a / f >= 0.5) {
      r.fail("accel_max", fmt(a) + " rad/s^2 is more than the firmware's speed planner takes at " + fmt(f) + " Hz PWM (below " +
                              fmt(std::min(524287.0, 0.5 * f)) + " rad/s^2)");
    }
    if (sc.jerk_max * u > 8388607.0) r.fail("jerk_max", fmt(sc.jerk_max * u) + " rad/s^3 is more than the firmware's 8388607 rad/s^3");
    for (const Table& g : segs) {
      RefSegmentSpec x;
      x.ramp = g.text("kind") == "ramp";
      x.line = g.line("kind");
      if (x.ramp) {
        x.to = g.number("to");
      } else {
        x.duration_s = g.number("duration_s");
      }
      sc.segments.push_back(x);
    }
    sc.moves = plan_segments(sc, sc.board.f_pwm_Hz);
  } else {
    for (const char* k : {"accel_max", "jerk_max"}) {
      if (r.has(k)) r.fail(k, "only for profile = 'segments'");
    }
    if (!segs.empty()) segs.front().fail_table("only with [reference] profile = 'segments'");
  }

  for (const Table& l : doc.tables("load")) {
    LoadTerm x;
    x.kind = pick<LoadKind>(l, "kind", {{"constant", LoadKind::constant}, {"step", LoadKind::step}, {"ramp", LoadKind::ramp},
                                        {"sine", LoadKind::sine}, {"speed_proportional", LoadKind::speed_proportional}});
    switch (x.kind) {
      case LoadKind::constant: x.value_Nm = l.number("value_Nm"); break;
      case LoadKind::step: x.value_Nm = l.number("value_Nm"), x.t_s = l.number("t_s"); break;
      case LoadKind::ramp: x.value_Nm = l.number("value_Nm"), x.t_s = l.number("t_s"), x.duration_s = l.number("duration_s"); break;
      case LoadKind::sine: x.amplitude_Nm = l.number("amplitude_Nm"), x.freq_Hz = l.number("freq_Hz"); break;
      case LoadKind::speed_proportional: x.k_Nms = l.number("k_Nms"); break;
    }
    sc.loads.push_back(x);
  }

  const Table m = doc.table("measurement");
  sc.perturbation = pick<Perturbation>(m, "perturbation", {{"none", Perturbation::none}, {"eq33", Perturbation::eq33}, {"eq34", Perturbation::eq34}});
  if (m.has("snr_dB")) {
    sc.snr_set = true;
    sc.snr_dB = m.number("snr_dB");
    if (!m.has("signal_rms_A")) m.fail("signal_rms_A", "missing (snr_dB is relative to this signal level)");
    sc.signal_rms_A = m.number("signal_rms_A");
    if (m.has("noise_A_rms")) m.fail("noise_A_rms", "give either snr_dB or noise_A_rms, not both");
    sc.noise_A_rms = sc.signal_rms_A / std::pow(10.0, sc.snr_dB / 20.0);
  } else {
    if (m.has("signal_rms_A")) m.fail("signal_rms_A", "only with snr_dB");
    sc.noise_A_rms = m.number("noise_A_rms");
  }
  sc.offset_A = m.number("offset_A");
  sc.gain_error = m.number("gain_error");
  sc.bus_noise_V_rms = m.number("bus_noise_V_rms");

  const Table inv = doc.table("inverter");
  sc.dead_zone_V = inv.number("dead_zone_V");
  sc.dead_zone_kind = pick<DeadZoneKind>(inv, "dead_zone_kind", {{"dead_zone", DeadZoneKind::dead_zone}, {"backlash", DeadZoneKind::backlash}});
  sc.dead_time_enabled = inv.boolean("dead_time");
  sc.break_comparator = inv.boolean("break_comparator");

  const Table b = doc.table("bus");
  sc.bus = pick<BusModel>(b, "model", {{"ideal", BusModel::ideal}, {"rc", BusModel::rc}});
  sc.v_source_V = b.has("v_source_V") ? b.number("v_source_V") : sc.board.v_bus_nominal_V;
  if (sc.v_source_V > sc.board.v_bus_max_V) b.fail("v_source_V", "above the board's v_bus_max_V (" + fmt(sc.board.v_bus_max_V) + " V)");
  if (sc.bus == BusModel::rc) {
    for (const char* k : {"r_source_ohm", "c_bus_F"}) {
      if (!b.has(k)) b.fail(k, "missing (required for model = 'rc')");
    }
    sc.r_source_ohm = b.number("r_source_ohm");
    sc.c_bus_F = b.number("c_bus_F");
    sc.source_sinks = b.boolean("source_sinks");
  } else {
    for (const char* k : {"r_source_ohm", "c_bus_F", "source_sinks"}) {
      if (b.has(k)) b.fail(k, "only for model = 'rc'");
    }
  }

  const Table ini = doc.table("initial");
  sc.theta0_rad = ini.number("theta_rad");
  sc.omega0_rad_s = ini.number("omega_rad_s");

  for (const Table& v : doc.tables("variation")) {
    Variation var;
    var.param = pick<VarParam>(v, "param", {{"R_ohm", VarParam::R_ohm}, {"L_H", VarParam::L_H}, {"F_Nms", VarParam::F_Nms}});
    var.shape = pick<VarShape>(v, "shape", {{"exp_rise", VarShape::exp_rise}, {"sine", VarShape::sine}, {"step", VarShape::step}});
    var.amplitude = v.number("amplitude");
    var.tau_s = v.number("tau_s");
    var.freq_Hz = v.number("freq_Hz");
    var.t0_s = v.number("t0_s");
    sc.variations.push_back(var);
  }
  for (const Table& f : doc.tables("fault")) sc.faults.push_back(parse_fault(f, sc));

  const Table o = doc.table("output");
  sc.decimation = static_cast<int>(o.integer("decimation"));
  sc.settle_time_s = o.number("settle_time_s");
  if (sc.settle_time_s >= sc.duration_s) o.fail("settle_time_s", "must be shorter than scenario.duration_s (" + fmt(sc.duration_s) + " s)");

  const Table ex = doc.table("expect");
  sc.expect_faults = ex.texts("fault");
  for (const std::string& f : sc.expect_faults) {
    if (!is_fault_name(f)) ex.fail("fault", "unknown fault '" + f + "' (expected one of: " + fault_name_list() + ")");
  }

  const Table pp = doc.table("paper");
  sc.paper_max_abs_id_A = pp.has("max_abs_id_A") ? pp.number("max_abs_id_A") : kNaN;
  sc.paper_max_abs_iq_err_A = pp.has("max_abs_iq_err_A") ? pp.number("max_abs_iq_err_A") : kNaN;
  sc.paper_max_speed_err_rpm = pp.has("max_speed_err_rpm") ? pp.number("max_speed_err_rpm") : kNaN;
  sc.paper_text = pp.text("text");

  const Table tg = doc.table("target");
  sc.target_max_speed_err_rpm = tg.has("max_speed_err_rpm") ? tg.number("max_speed_err_rpm") : kNaN;
  sc.target_max_abs_angle_err_rad = tg.has("max_abs_angle_err_rad") ? tg.number("max_abs_angle_err_rad") : kNaN;
  sc.target_max_voltage_limited_pct = tg.has("max_voltage_limited_pct") ? tg.number("max_voltage_limited_pct") : kNaN;
  sc.target_design = tg.has("design") ? tg.text("design") : "";
  sc.target_angle_source = tg.has("angle_source") ? tg.text("angle_source") : "";
  sc.target_text = tg.text("text");
  if (tg.present() && !sc.has_target()) tg.fail_table("no target value (max_speed_err_rpm, max_abs_angle_err_rad or max_voltage_limited_pct)");
  return sc;
}

bool Scenario::has_target() const {
  return std::isfinite(target_max_speed_err_rpm) || std::isfinite(target_max_abs_angle_err_rad) ||
         std::isfinite(target_max_voltage_limited_pct);
}

bool Scenario::target_applies(const std::string& design_name, const std::string& angle) const {
  return has_target() && (target_design.empty() || target_design == design_name) &&
         (target_angle_source.empty() || target_angle_source == angle);
}

RefSample paper31(double t) {
  // (31), piecewise linear, in the profile's own unit (value, slope per second)
  struct Piece {
    double t_end, slope, offset;
  };
  static constexpr Piece kPieces[] = {{0.5, 0, 0},        {1.5, 750, -375},      {3.5, 0, 750},  {4.5, 750, -1875},
                                      {6.5, 0, 1500},     {7.5, -2250, 16125},   {9.0, 0, -750}, {9.5, 1500, -14250},
                                      {1e300, 0, 0}};
  if (t < 0) return {0, 0};
  for (const Piece& p : kPieces) {
    if (t < p.t_end) return {p.slope * t + p.offset, p.slope};
  }
  return {0, 0};
}

std::vector<RefMove> plan_segments(const Scenario& s, double f) {
  const double u = rad_s_per_unit(s.ref_unit);
  const double a = s.accel_max * u, j = s.jerk_max * u;
  std::vector<RefMove> moves;
  double t = 0, w = 0;
  for (const RefSegmentSpec& g : s.segments) {
    if (!g.ramp) {
      t += g.duration_s;
      continue;
    }
    const double w1 = g.to * u, d = std::fabs(w1 - w);
    if (d == 0) continue;  // already there: the firmware plans only a hold
    // the planner's shape (firmware/control/reference.h, plan_speed_command): the peak
    // acceleration a_max if the move is long enough, the blends' peak jerk 1.5 a / T_b <= j_max,
    // every part in whole periods rounded up and the acceleration recomputed so the move ends at w1
    const double ap = d * j >= 1.5 * a * a ? a : std::sqrt(d * j / 1.5);
    const double nb = std::max(2.0, std::ceil(1.5 * ap * f / j));
    const double nlin = std::max(0.0, std::ceil(d * f / ap) - std::floor(1.5 * ap * f / j));
    if (nb > 65535) {
      throw ConfigError(s.file + ":" + std::to_string(g.line) + ": [[segment]] ramp to " + fmt(g.to) +
                        ": its jerk-limited blend lasts more than 65535 PWM periods (the planner's limit): raise reference.jerk_max");
    }
    t = std::round(t * f) / f;  // the firmware starts a move at a period
    moves.push_back({t, w, w1, nb / f, nlin / f, d * f / (nb + nlin), g.line});
    t = moves.back().t_end_s();
    w = w1;
  }
  return moves;
}

namespace {
// A ramp of the segment list at t (see RefMove): smoothstep blend up, constant acceleration,
// smoothstep blend down.
RefSample move_sample(const RefMove& m, double t) {
  const double sg = m.w1_rad_s >= m.w0_rad_s ? 1.0 : -1.0, a = sg * m.a_peak_rad_s2, tb = m.T_b_s;
  const double tau = t - m.t0_s;
  if (tau < tb) {
    const double x = tau / tb;
    return {m.w0_rad_s + a * tb * (x * x * x - 0.5 * x * x * x * x), a * (3 * x * x - 2 * x * x * x)};
  }
  if (tau < tb + m.T_lin_s) return {m.w0_rad_s + a * (0.5 * tb + (tau - tb)), a};
  if (tau < 2 * tb + m.T_lin_s) {
    const double x = (tau - tb - m.T_lin_s) / tb;
    return {m.w0_rad_s + a * (0.5 * tb + m.T_lin_s + tb * (x - x * x * x + 0.5 * x * x * x * x)), a * (1 - 3 * x * x + 2 * x * x * x)};
  }
  return {m.w1_rad_s, 0};
}
}  // namespace

RefSample reference(const Scenario& s, double t) {
  if (s.ref_profile == RefProfile::segments) {
    // the last ramp that has started (moves are in time order; few of them)
    const auto it = std::upper_bound(s.moves.begin(), s.moves.end(), t, [](double x, const RefMove& m) { return x < m.t0_s; });
    return it == s.moves.begin() ? RefSample{0, 0} : move_sample(*(it - 1), t);
  }
  RefSample r{0, 0};
  if (s.ref_profile == RefProfile::paper31) {
    r = paper31(t);
  } else if (s.ref_profile == RefProfile::constant) {
    r = {s.ref_value, 0};
  }
  const double k = s.ref_scale * rad_s_per_unit(s.ref_unit);
  return {r.omega_rad_s * k, r.domega_rad_s2 * k};
}

double load_torque_Nm(const Scenario& s, double t) {
  double T = 0;
  for (const LoadTerm& l : s.loads) {
    switch (l.kind) {
      case LoadKind::constant: T += l.value_Nm; break;
      case LoadKind::step: T += t >= l.t_s ? l.value_Nm : 0.0; break;
      case LoadKind::ramp: T += l.value_Nm * std::clamp((t - l.t_s) / l.duration_s, 0.0, 1.0); break;
      case LoadKind::sine: T += l.amplitude_Nm * std::sin(2 * M_PI * l.freq_Hz * t); break;
      case LoadKind::speed_proportional: break;  // load_speed_coefficient_Nms
    }
  }
  return T;
}

double load_speed_coefficient_Nms(const Scenario& s) {
  double k = 0;
  for (const LoadTerm& l : s.loads) k += l.kind == LoadKind::speed_proportional ? l.k_Nms : 0.0;
  return k;
}

double variation_factor(const Scenario& s, VarParam p, double t) {
  double f = 1.0;
  for (const Variation& v : s.variations) {
    if (v.param != p || t < v.t0_s) continue;
    const double tt = t - v.t0_s;
    switch (v.shape) {
      case VarShape::exp_rise: f *= 1.0 + v.amplitude * (1.0 - std::exp(-tt / v.tau_s)); break;
      case VarShape::sine: f *= 1.0 + v.amplitude * std::sin(2 * M_PI * v.freq_Hz * tt); break;
      case VarShape::step: f *= 1.0 + v.amplitude; break;
    }
  }
  return f;
}

}  // namespace hinf::sim
