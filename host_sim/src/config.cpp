// Scenario files (TOML) against the scenario schema of tools/config; the cross-checks between
// keys (and against the motor and the board) are here.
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
                            {"command_timeout", FaultKind::command_timeout}});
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

  const Table r = doc.table("reference");
  sc.ref_profile = pick<RefProfile>(r, "profile", {{"paper31", RefProfile::paper31}, {"constant", RefProfile::constant}, {"zero", RefProfile::zero}});
  sc.ref_unit = pick<SpeedUnit>(r, "unit", {{"rpm", SpeedUnit::rpm}, {"rad/s", SpeedUnit::rad_s}});
  if (sc.ref_profile == RefProfile::constant && !r.has("value")) r.fail("value", "missing (required for profile = 'constant')");
  sc.ref_value = r.has("value") ? r.number("value") : 0.0;
  sc.ref_scale = r.number("scale");

  const Table l = doc.table("load");
  sc.load = pick<LoadKind>(l, "kind", {{"none", LoadKind::none}, {"constant", LoadKind::constant}, {"sine", LoadKind::sine}, {"step", LoadKind::step}});
  if (sc.load == LoadKind::sine && !(l.has("amplitude_Nm") && l.has("freq_Hz"))) l.fail("amplitude_Nm", "kind = 'sine' needs amplitude_Nm and freq_Hz");
  if ((sc.load == LoadKind::constant || sc.load == LoadKind::step) && !l.has("value_Nm")) {
    l.fail("value_Nm", "missing (required for kind = '" + l.text("kind") + "')");
  }
  sc.load_amplitude_Nm = l.has("amplitude_Nm") ? l.number("amplitude_Nm") : 0.0;
  sc.load_freq_Hz = l.has("freq_Hz") ? l.number("freq_Hz") : 0.0;
  sc.load_value_Nm = l.has("value_Nm") ? l.number("value_Nm") : 0.0;
  sc.load_step_t_s = l.number("t_s");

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
  } else {
    for (const char* k : {"r_source_ohm", "c_bus_F"}) {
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
  return sc;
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

RefSample reference(const Scenario& s, double t) {
  RefSample r{0, 0};
  if (s.ref_profile == RefProfile::paper31) {
    r = paper31(t);
  } else if (s.ref_profile == RefProfile::constant) {
    r = {s.ref_value, 0};
  }
  const double k = s.ref_scale * (s.ref_unit == SpeedUnit::rpm ? 2.0 * M_PI / 60.0 : 1.0);
  return {r.omega_rad_s * k, r.domega_rad_s2 * k};
}

double load_torque_Nm(const Scenario& s, double t) {
  switch (s.load) {
    case LoadKind::none: return 0;
    case LoadKind::constant: return s.load_value_Nm;
    case LoadKind::sine: return s.load_amplitude_Nm * std::sin(2 * M_PI * s.load_freq_Hz * t);
    case LoadKind::step: return t >= s.load_step_t_s ? s.load_value_Nm : 0.0;
  }
  return 0;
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
