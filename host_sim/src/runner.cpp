// Scenario runner (see sim/runner.h).
#include "sim/runner.h"

#include <toml++/toml.h>

#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "hal_host/registers.h"

namespace hinf::sim {
namespace {

namespace fs = std::filesystem;
constexpr double kRpm = 60.0 / (2.0 * M_PI);

double wrap_pi(double a) {
  a = std::fmod(a + M_PI, 2 * M_PI);
  if (a < 0) a += 2 * M_PI;
  return a - M_PI;
}

std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream os;
  os << std::setprecision(9) << v;
  return os.str();
}

std::string json_str(const std::string& s) {
  std::string r = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') r += '\\';
    if (static_cast<unsigned char>(c) < 0x20) continue;
    r += c;
  }
  return r + "\"";
}

// Firmware conversation: lines over the HAL byte stream. Frames of the framed protocol
// (0x00 ... 0x00, firmware/proto/proto.h) are skipped here; with a bridge every byte is also
// copied to `mirror`.
struct Link {
  std::string partial;
  std::vector<std::string> lines;
  std::vector<std::uint8_t>* mirror = nullptr;
  bool in_frame = false, frame_data = false;
  void send(const std::string& s) {
    auto& rx = hal::host::regs().rx;
    for (char c : s) rx.push_back(static_cast<std::uint8_t>(c));
    rx.push_back('\n');
  }
  void drain() {
    auto& tx = hal::host::regs().tx;
    while (!tx.empty()) {
      const char c = static_cast<char>(tx.front());
      tx.pop_front();
      if (mirror) mirror->push_back(static_cast<std::uint8_t>(c));
      if (c == '\0' || in_frame) {  // a frame: not a console line
        if (c != '\0') {
          frame_data = true;
        } else if (!in_frame) {
          in_frame = true, frame_data = false, partial.clear();
        } else if (frame_data) {
          in_frame = false;
        }
        continue;
      }
      if (c == '\n') {
        lines.push_back(partial);
        partial.clear();
      } else {
        partial.push_back(c);
      }
    }
  }
};

}  // namespace

std::string metrics_json(const Metrics& m) {
  std::ostringstream o;
  o << "{\n";
  o << "  \"scenario\": " << json_str(m.scenario) << ",\n";
  o << "  \"controller\": " << json_str(m.controller) << ",\n";
  o << "  \"design\": " << json_str(m.design) << ",\n";
  o << "  \"motor\": " << json_str(m.motor) << ",\n";
  o << "  \"motor_source\": " << json_str(m.motor_source) << ",\n";
  o << "  \"angle_source\": " << json_str(m.angle_source) << ",\n";
  o << "  \"duration_s\": " << num(m.duration_s) << ",\n";
  o << "  \"periods\": " << m.periods << ",\n";
  o << "  \"settle_time_s\": " << num(m.settle_time_s) << ",\n";
  o << "  \"window\": \"max/rms values over t >= settle_time_s; peaks over the whole run\",\n";
  o << "  \"max_abs_id_A\": " << num(m.max_abs_id_A) << ",\n";
  o << "  \"max_abs_iq_err_A\": " << num(m.max_abs_iq_err_A) << ",\n";
  o << "  \"iq_ref_source\": " << json_str(m.iq_ref_source) << ",\n";
  o << "  \"max_speed_err_rpm\": " << num(m.max_speed_err_rpm) << ",\n";
  o << "  \"rms_speed_err_rpm\": " << num(m.rms_speed_err_rpm) << ",\n";
  o << "  \"max_abs_angle_err_rad\": " << (m.angle_published ? num(m.max_abs_angle_err_rad) : "null") << ",\n";
  o << "  \"peak_phase_voltage_V\": " << num(m.peak_phase_voltage_V) << ",\n";
  o << "  \"gates_on_at_end\": " << (m.gates_on_at_end ? "true" : "false") << ",\n";
  o << "  \"voltage_limited_fraction\": " << num(m.voltage_limited_fraction) << ",\n";
  o << "  \"peak_phase_current_A\": " << num(m.peak_phase_current_A) << ",\n";
  o << "  \"energy_in_J\": " << num(m.energy_in_J) << ",\n";
  o << "  \"energy_balance_rel_err\": " << num(m.energy_balance_rel_err) << ",\n";
  o << "  \"faults\": [";
  for (std::size_t k = 0; k < m.faults.size(); ++k) {
    o << (k ? ", " : "") << "{\"t_s\": " << num(m.faults[k].t_s) << ", \"kind\": " << json_str(m.faults[k].kind) << "}";
  }
  o << "],\n";
  if (!m.injected.empty()) {  // [[fault]] results (sim/faults.h)
    o << "  \"injected_faults\": [";
    for (std::size_t k = 0; k < m.injected.size(); ++k) {
      const FaultResult& f = m.injected[k];
      o << (k ? ",\n    " : "\n    ") << "{\"kind\": " << json_str(f.kind) << ", \"t_inject_s\": " << num(f.t_inject_s)
        << ", \"t_condition_s\": " << num(f.t_condition_s) << ", \"t_fault_state_s\": " << num(f.t_fault_state_s)
        << ", \"t_fault_line_s\": " << num(f.t_fault_line_s) << ", \"t_gates_off_s\": " << num(f.t_gates_off_s)
        << ", \"latency_periods\": " << num(f.latency_periods)
        << ", \"latency_from_condition_periods\": " << num(f.latency_from_condition_periods)
        << ", \"detect_latency_periods\": " << num(f.detect_latency_periods)
        << ", \"peak_phase_current_A\": " << num(f.peak_phase_current_A) << ", \"peak_over_trip\": " << num(f.peak_over_trip)
        << ", \"peak_switch_current_A\": " << num(f.peak_switch_current_A)
        << ", \"gates_were_off\": " << (f.gates_were_off ? "true" : "false") << ", \"watchdog\": " << (f.watchdog ? "true" : "false")
        << ", \"fault_code\": " << f.fault_code << ", \"fault_text\": " << json_str(f.fault_text)
        << ", \"snapshot\": " << json_str(f.snapshot) << "}";
    }
    o << "\n  ],\n";
  }
  o << "  \"wall_time_s\": " << num(m.wall_s) << ",\n";
  o << "  \"cpu_time_s\": " << num(m.cpu_s) << ",\n";
  o << "  \"real_time_factor\": " << num(m.real_time_factor) << "\n";
  o << "}\n";
  return o.str();
}

std::string design_motor_file(const std::string& design, const Scenario& sc) {
  std::string table;
  if (design == "paper" || design == "paper_without_hinf") table = "paper_20k";
  else if (design == "robust") table = "robust";
  else return "";
  const fs::path f = fs::path(sc.file).parent_path() / ".." / "designs" / (table + ".toml");
  if (!fs::exists(f)) return "";
  toml::table t;
  try {
    t = toml::parse_file(f.string());
  } catch (const toml::parse_error& e) {
    throw ConfigError(f.string() + ": TOML syntax error: " + std::string(e.description()));
  }
  const auto m = t["design"]["motor"].value<std::string>();
  if (!m) throw ConfigError(f.string() + ": key 'design.motor' missing (needed to run design '" + design + "')");
  return (f.parent_path() / *m).lexically_normal().string();
}

Metrics run_scenario(const Scenario& sc_in, const RunOptions& opt, const AppHooks& app) {
  Scenario sc = sc_in;
  const std::string design = opt.design.empty() ? sc_in.design : opt.design;
  // the plant is the motor the design's gain table was made for (the scenario's motor for a design
  // without a table, or when --motor says otherwise)
  const std::string table_motor = design_motor_file(design, sc_in);
  const std::string motor_file = !opt.motor_file.empty() ? opt.motor_file : table_motor;
  if (!motor_file.empty() && fs::path(motor_file).lexically_normal() != fs::path(sc.motor_file).lexically_normal()) {
    sc.motor_file = motor_file;
    sc.motor = load_motor(motor_file);
  }
  check_board_matches_firmware(sc.board);
  Metrics mt;
  mt.scenario = sc.name;
  mt.design = design;
  mt.motor = sc.motor.name;
  mt.motor_source = !opt.motor_file.empty() ? "--motor" : (!table_motor.empty() ? "design table" : "scenario");
  mt.angle_source = opt.angle.empty() ? sc.angle_source : opt.angle;
  if (mt.angle_source != "true" && mt.angle_source != "estimated") {
    throw ConfigError("--angle: expected 'true' or 'estimated', got '" + mt.angle_source + "'");
  }
  const double duration = opt.duration_s > 0 ? opt.duration_s : sc.duration_s;
  const int decim = opt.decimation > 0 ? opt.decimation : sc.decimation;
  mt.duration_s = duration;
  mt.settle_time_s = std::min(sc.settle_time_s, 0.5 * duration);

  EmulatorConfig cfg;
  cfg.board = sc.board;
  const Motor& mo = sc.motor;
  cfg.motor = PlantParams{mo.R_ohm, mo.L_H, mo.phi_Wb, mo.J_kgm2, mo.F_Nms, mo.KT_NmPerA, mo.pole_pairs};
  cfg.dead_time_enabled = sc.dead_time_enabled;
  cfg.i_trip_A = sc.break_comparator ? 0.0 : -1.0;  // 0: the board's i_trip_A; < 0: no hardware break
  cfg.bus = sc.bus;
  cfg.v_source_V = sc.v_source_V;
  cfg.r_source_ohm = sc.r_source_ohm;
  cfg.c_bus_F = sc.c_bus_F;
  cfg.adc_noise_A_rms = sc.noise_A_rms;
  cfg.adc_offset_A = sc.offset_A;
  cfg.adc_gain_error = sc.gain_error;
  cfg.seed = sc.seed;
  cfg.dead_zone_V = sc.dead_zone_V;
  cfg.dead_zone_kind = sc.dead_zone_kind;
  cfg.theta0_rad = sc.theta0_rad;
  cfg.omega0_rad_s = sc.omega0_rad_s;
  Emulator emu(cfg);  // resets the HAL registers
  auto exact_inputs = [&sc](double t) {
    PeriodInputs in;
    in.load_Nm = load_torque_Nm(sc, t);
    in.R_scale = variation_factor(sc, VarParam::R_ohm, t);
    in.L_scale = variation_factor(sc, VarParam::L_H, t);
    in.F_scale = variation_factor(sc, VarParam::F_Nms, t);
    if (sc.perturbation == Perturbation::eq33) {
      in.w_d_A = in.w_q_A = 1e-2 * std::cos(0.1 * M_PI * t) * std::exp(-2 * t);
    } else if (sc.perturbation == Perturbation::eq34) {
      in.w_d_A = in.w_q_A = 1e-2 * std::cos(M_PI * t);
    }
    return in;
  };
  // The scenario inputs are smooth and slow (<= 5 Hz) unless they contain a step: then they are
  // evaluated exactly every period. Smooth inputs are evaluated exactly every 8 periods (400 us
  // at 20 kHz) and interpolated linearly in between: relative error <= (2 pi f 8 Ts)^2 / 8
  // = 2e-5 for the 5 Hz load (32); it saves the library calls of every period.
  bool has_step = sc.load == LoadKind::step;
  for (const Variation& v : sc.variations) has_step = has_step || v.shape == VarShape::step;
  const double knot_dt = 8 * emu.Ts_s();
  struct Knots {
    double t0 = -1, t1 = -1;
    PeriodInputs a, b;
  } kn;
  // The measurement perturbation (33)/(34) is the paper's disturbance of the compensator's input:
  // it acts from the first time the firmware enables the bridge, i.e. after its offset
  // calibration (gates off), which would otherwise learn its 10 mA as a sensor offset and keep it
  // as a permanent current-measurement error (design.md: ~17 rpm per 10 mA).
  bool controlling = false;
  auto perturbation_gate = [&controlling](PeriodInputs in) {
    controlling = controlling || hal::host::regs().moe;
    if (!controlling) in.w_d_A = in.w_q_A = 0.0;
    return in;
  };
  emu.inputs = [&, has_step, knot_dt](double t) {
    if (has_step) return perturbation_gate(exact_inputs(t));
    if (!(t >= kn.t0 && t < kn.t1 - 1e-12)) {
      const bool next = std::fabs(t - kn.t1) < 1e-9;  // the usual case: continue from the last knot
      kn.a = next ? kn.b : exact_inputs(t);
      kn.t0 = t;
      kn.t1 = t + knot_dt;
      kn.b = exact_inputs(kn.t1);
    }
    const double f = (t - kn.t0) / knot_dt;
    PeriodInputs in;
    in.load_Nm = kn.a.load_Nm + f * (kn.b.load_Nm - kn.a.load_Nm);
    in.R_scale = kn.a.R_scale + f * (kn.b.R_scale - kn.a.R_scale);
    in.L_scale = kn.a.L_scale + f * (kn.b.L_scale - kn.a.L_scale);
    in.F_scale = kn.a.F_scale + f * (kn.b.F_scale - kn.a.F_scale);
    in.w_d_A = kn.a.w_d_A + f * (kn.b.w_d_A - kn.a.w_d_A);
    in.w_q_A = kn.a.w_q_A + f * (kn.b.w_q_A - kn.a.w_q_A);
    return perturbation_gate(in);
  };
  // ISR wrapper: record the true angle at the ISR instant next to the firmware's estimate
  std::uint32_t theta_isr_q32 = 0;
  std::uint64_t isr_calls = 0;
  emu.isr = [&]() {
    app.isr();
    theta_isr_q32 = emu.theta_isr_q32();
    ++isr_calls;
  };

  FaultInjector inj(sc, emu);  // [[fault]] entries (sim/faults.h); inert without them
  Link link;
  std::vector<std::uint8_t> bridge_tx;
  bool setup_done = false;  // with a bridge, later `err` lines answer its client
  if (opt.bridge) link.mirror = &bridge_tx;
  {
    std::ostringstream m;
    m << std::setprecision(12) << "motor " << mo.R_ohm << " " << mo.L_H << " " << mo.phi_Wb << " " << mo.pole_pairs << " "
      << mo.J_kgm2 << " " << mo.F_Nms << " " << mo.KT_NmPerA;
    link.send(m.str());
    link.send("design " + mt.design);
    link.send("angle " + mt.angle_source);
    // an inverter without dead time ([inverter] dead_time = false, validation): the firmware must
    // not compensate one (0.48 V per phase at 500 ns, 48 V)
    if (!sc.dead_time_enabled) link.send("deadtime_comp off");
    // a known input dead zone ([inverter] dead_zone_V, kind dead_zone): the firmware inverts it
    // (a backlash is a different nonlinearity: not compensated)
    if (sc.dead_zone_V > 0 && sc.dead_zone_kind == DeadZoneKind::dead_zone) {
      std::ostringstream z;
      z << std::setprecision(6) << "deadzone_comp " << sc.dead_zone_V;
      link.send(z.str());
    }
    link.send("id");  // after the configuration: the reply names the design and angle source in use
    const std::string unit = sc.ref_unit == SpeedUnit::rpm ? "rpm" : "rad_s";
    if (sc.ref_profile == RefProfile::paper31) {
      std::ostringstream r;
      r << std::setprecision(12) << "ref paper31 " << unit << " " << sc.ref_scale;
      link.send(r.str());
    } else if (sc.ref_profile == RefProfile::constant) {
      std::ostringstream r;
      r << std::setprecision(12) << "ref constant " << unit << " " << sc.ref_value * sc.ref_scale;
      link.send(r.str());
    } else {
      link.send("ref zero");
    }
    for (const std::string& c : inj.boot_commands()) link.send(c);
    link.send("run");
  }
  app.init();
  auto check_replies = [&](double t) {
    link.drain();
    for (const std::string& l : link.lines) {
      if (l.rfind("ok id ", 0) == 0) mt.controller = l.substr(6);
      if (l.rfind("fault", 0) == 0) mt.faults.push_back({t, "firmware: " + l});
      inj.on_line(l, t);
      if (l.rfind("err", 0) == 0) {
        // the motor line is informational: a firmware with the motor compiled in may refuse it
        if (l.rfind("err motor", 0) == 0 || l.rfind("err unknown", 0) == 0) continue;
        // the inverter-compensation commands are optional: a controller without them (the
        // stand-in) answers "unknown command" and runs uncompensated
        if ((l.rfind("err deadtime_comp", 0) == 0 || l.rfind("err deadzone_comp", 0) == 0) &&
            l.find("unknown command") != std::string::npos)
          continue;
        if (opt.bridge && setup_done) continue;
        throw SimError("the firmware application refused a command: " + l);
      }
    }
    link.lines.clear();
  };
  app.background();
  check_replies(0);
  setup_done = true;

  std::ofstream csv;
  if (!opt.out_dir.empty()) {
    fs::create_directories(opt.out_dir);
    csv.open(fs::path(opt.out_dir) / "trace.csv");
    if (!csv) throw ConfigError("--out: cannot write " + (fs::path(opt.out_dir) / "trace.csv").string());
    csv << "t_s,omega_rpm,omega_ref_rpm,speed_err_rpm,i_a_A,i_b_A,i_c_A,i_alpha_A,i_beta_A,i_d_A,i_q_A,i_ref_A,iq_err_A,"
           "theta_rad,theta_hat_rad,angle_err_rad,v_alpha_V,v_beta_V,v_bus_V,load_Nm,R_ohm,L_H,F_Nms,gates_on\n";
    csv << std::setprecision(7);
  }

  const auto n = static_cast<std::uint64_t>(std::llround(duration / emu.Ts_s()));
  const bool tty = opt.progress && isatty(2);
  int last_pct = -1;
  double sum_e2 = 0;
  std::uint64_t n_e = 0, n_run = 0, n_limited = 0;
  bool broke = false;
  bool iref_from_probe = false;
  double peak_v2 = 0;  // peak squared period-average phase voltage
  const auto wall0 = std::chrono::steady_clock::now();
  const std::clock_t cpu0 = std::clock();
  const double e0 = emu.magnetic_energy_J() + emu.kinetic_energy_J();
  const auto& regs = hal::host::regs();
  const bool faults = inj.active();  // without [[fault]] entries the injector's hooks do nothing
  for (std::uint64_t k = 0; k < n; ++k) {
    if (faults) inj.before_period(emu.t_s());
    emu.step_period();
    const double t = emu.t_s();
    if (!faults || inj.background_allowed(t)) app.background();
    if (faults) inj.after_period(t, [&link](const std::string& c) { link.send(c); });
    if (!hal::host::regs().tx.empty()) check_replies(t);
    if (opt.bridge) {
      opt.bridge->period(t, isr_calls, theta_isr_q32, bridge_tx);
      bridge_tx.clear();
    }
    if (emu.break_event() && !broke) {
      broke = true;
      mt.faults.push_back({emu.break_time_s(), "break: hardware overcurrent trip, all switches off"});
    }
    const PlantState& x = emu.state();
    const double th = emu.theta_e_rad();
    const double c = emu.cos_theta_e(), s = emu.sin_theta_e();
    const double id = x.i_alpha_A * c + x.i_beta_A * s, iq = -x.i_alpha_A * s + x.i_beta_A * c;
    const RefSample ref = reference(sc, t);
    const bool have_iref = regs.probe_written_mask & (1U << static_cast<unsigned>(hal::Probe::i_ref_uA));
    const double iref = have_iref ? regs.probe[static_cast<std::size_t>(hal::Probe::i_ref_uA)] * 1e-6
                                  : (mo.F_Nms * ref.omega_rad_s + mo.J_kgm2 * ref.domega_rad_s2) / mo.KT_NmPerA;
    const bool have_th = regs.probe_written_mask & (1U << static_cast<unsigned>(hal::Probe::theta_hat_q32));
    const auto th_hat_q32 = static_cast<std::uint32_t>(regs.probe[static_cast<std::size_t>(hal::Probe::theta_hat_q32)]);
    const double th_hat = th_hat_q32 * (2 * M_PI / 4294967296.0);
    // angle error at the ISR instant, wrapped to [-pi, pi) by the binary-angle difference
    const double aerr = have_th ? static_cast<std::int32_t>(theta_isr_q32 - th_hat_q32) * (2 * M_PI / 4294967296.0) : NAN;
    const double serr = (x.omega_rad_s - ref.omega_rad_s) * kRpm;
    // peak |v| as the root of the peak |v|^2 (sqrt is monotone and correctly rounded: the same value)
    const double vmag2 = emu.v_alpha_avg_V() * emu.v_alpha_avg_V() + emu.v_beta_avg_V() * emu.v_beta_avg_V();
    peak_v2 = std::max(peak_v2, vmag2);
    if (t >= mt.settle_time_s) {
      mt.max_abs_id_A = std::max(mt.max_abs_id_A, std::fabs(id));
      mt.max_abs_iq_err_A = std::max(mt.max_abs_iq_err_A, std::fabs(iq - iref));
      mt.max_speed_err_rpm = std::max(mt.max_speed_err_rpm, std::fabs(serr));
      if (have_th) mt.max_abs_angle_err_rad = std::max(mt.max_abs_angle_err_rad, std::fabs(aerr));
      sum_e2 += serr * serr;
      ++n_e;
      // voltage limit active (firmware probe user1, RUN only: drive_state 3 is the app's RUN)
      if ((regs.probe_written_mask & (1U << static_cast<unsigned>(hal::Probe::user1))) &&
          regs.probe[static_cast<std::size_t>(hal::Probe::drive_state)] == 3) {
        ++n_run;
        if (regs.probe[static_cast<std::size_t>(hal::Probe::user1)] == 1) ++n_limited;
      }
    }
    mt.angle_published = mt.angle_published || have_th;
    iref_from_probe = have_iref;
    if (csv.is_open() && (k % static_cast<std::uint64_t>(decim) == 0)) {
      const auto i = emu.i_abc_A();
      const PeriodInputs& pin = emu.current_inputs();
      const double row[] = {t, x.omega_rad_s * kRpm, ref.omega_rad_s * kRpm, serr, i[0], i[1], i[2], x.i_alpha_A,
                            x.i_beta_A, id, iq, iref, iq - iref, wrap_pi(th), have_th ? wrap_pi(th_hat) : NAN, aerr,
                            emu.v_alpha_avg_V(), emu.v_beta_avg_V(), x.v_bus_V, pin.load_Nm, mo.R_ohm * pin.R_scale,
                            mo.L_H * pin.L_scale, mo.F_Nms * pin.F_scale, regs.moe ? 1.0 : 0.0};
      // std::to_chars: shortest round-trip text, much faster than iostream formatting
      char buf[64 * 24];
      char* p = buf;
      for (std::size_t c = 0; c < sizeof row / sizeof row[0]; ++c) {
        if (c) *p++ = ',';
        if (std::isfinite(row[c])) {
          p = std::to_chars(p, buf + sizeof buf, static_cast<float>(row[c])).ptr;
        } else {
          *p++ = 'n', *p++ = 'a', *p++ = 'n';
        }
      }
      *p++ = '\n';
      csv.write(buf, p - buf);
    }
    if (tty) {
      const int pct = static_cast<int>(100 * (k + 1) / n);
      if (pct != last_pct) {
        last_pct = pct;
        std::fprintf(stderr, "\r%-24s [%-50s] %3d%%  t = %6.2f s", sc.name.c_str(), std::string(pct / 2, '#').c_str(), pct, t);
        std::fflush(stderr);
      }
    }
  }
  if (tty) std::fprintf(stderr, "\n");
  mt.peak_phase_voltage_V = std::sqrt(peak_v2);
  if (emu.watchdog_fired()) mt.faults.push_back({emu.watchdog_time_s(), "watchdog: emulated IWDG expired, outputs forced off"});
  mt.injected = inj.finish();
  mt.iq_ref_source = iref_from_probe ? "firmware probe i_ref_uA" : "scenario reference through (21), nominal motor";
  mt.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  mt.cpu_s = static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC;
  mt.periods = n;
  mt.real_time_factor = mt.wall_s > 0 ? duration / mt.wall_s : 0;
  mt.rms_speed_err_rpm = n_e ? std::sqrt(sum_e2 / static_cast<double>(n_e)) : 0;
  mt.voltage_limited_fraction = n_run ? static_cast<double>(n_limited) / static_cast<double>(n_run) : 0;
  mt.peak_phase_current_A = emu.peak_abs_phase_current_A();
  mt.gates_on_at_end = hal::host::regs().moe;
  const PlantState& x = emu.state();
  mt.energy_in_J = x.e_in_J;
  const double out = x.e_cu_J + x.e_fric_J + x.e_load_J + emu.magnetic_energy_J() + emu.kinetic_energy_J() - e0;
  const double scale = std::max({std::fabs(x.e_in_J), x.e_cu_J, 1e-12});
  mt.energy_balance_rel_err = (x.e_in_J - out) / scale;
  if (mt.controller.empty()) mt.controller = "(did not answer 'id')";

  if (!opt.out_dir.empty()) {
    csv.close();
    std::ofstream js(fs::path(opt.out_dir) / "metrics.json");
    js << metrics_json(mt);
    js.close();
    if (opt.plot) {
      if (opt.python.empty() || opt.plot_script.empty()) {
        std::fprintf(stderr, "hil: no Python with matplotlib configured (HINF_PYTHON): plot skipped\n");
      } else {
        std::ostringstream title;
        title << sc.name << " (" << mt.controller << ", design " << mt.design << ", angle " << mt.angle_source << ")";
        auto q = [](const std::string& s) {
          std::string r = "'";
          for (char c : s) r += c == '\'' ? std::string("'\\''") : std::string(1, c);
          return r + "'";
        };
        const std::string cmd = q(opt.python) + " " + q(opt.plot_script) + " " + q(opt.out_dir) + " " + q(title.str());
        if (std::system(cmd.c_str()) != 0) std::fprintf(stderr, "hil: warning: the plot script failed (%s)\n", cmd.c_str());
      }
    }
  }
  return mt;
}

namespace {
std::string row_dir(const std::string& scenario, const std::string& design, const std::string& angle) {
  return scenario + "_" + design + "_angle_" + (angle == "true" ? "true" : "estimated");
}
}  // namespace

ReportResult run_report(const std::vector<std::string>& files, const RunOptions& opt, const AppHooks& app,
                        const std::vector<std::string>& angles, const std::vector<std::string>& designs,
                        const std::vector<double>& initial_angles) {
  struct Row {
    Scenario sc;
    std::string angle, design;
    Metrics m;
    std::string status;  // "" ok, else why there are no numbers
  };
  std::vector<Scenario> scs;
  for (const std::string& f : files) scs.push_back(load_scenario(f));
  std::sort(scs.begin(), scs.end(), [](const Scenario& a, const Scenario& b) { return a.figure < b.figure; });
  std::vector<Row> rows;
  for (const Scenario& sc : scs) {
    std::vector<std::string> ds = designs;
    // A scenario whose own design is not in the list is about that design (Fig. 3:
    // paper_without_hinf, the paper's law without its H-infinity layer): it runs with that design
    // alone. With any other design it is the same run as another figure's (Fig. 3 = Fig. 4).
    const std::string own = opt.design.empty() ? sc.design : opt.design;
    if (std::find(ds.begin(), ds.end(), own) == ds.end()) ds = {own};
    std::vector<std::string> as = angles;
    if (as.empty()) as.push_back(opt.angle.empty() ? sc.angle_source : opt.angle);
    for (const std::string& d : ds)
      for (const std::string& a : as) rows.push_back({sc, a, d, {}, ""});
  }
  ReportResult res;
  double sim_total = 0, wall_total = 0;
  std::string controller;
  for (Row& r : rows) {
    RunOptions o = opt;
    o.angle = r.angle;
    o.design = r.design;
    o.out_dir = (fs::path(opt.out_dir) / row_dir(r.sc.name, r.design, r.angle)).string();
    try {
      r.m = run_scenario(r.sc, o, app);
      sim_total += r.m.duration_s;
      wall_total += r.m.wall_s;
      controller = r.m.controller;
      ++res.runs_ok;
    } catch (const SimError& e) {
      const std::string msg = e.what();
      if (msg.find("refused a command") != std::string::npos) {
        r.status = "not supported by the controller (" + msg.substr(msg.rfind(':') + 2) + ")";
        ++res.runs_refused;
      } else {
        r.status = "RUN STOPPED: " + msg;
        ++res.runs_failed;
      }
      std::fprintf(stderr, "hil report: %s (angle %s): %s\n", r.sc.name.c_str(), r.angle.c_str(), r.status.c_str());
    }
  }
  // Initial-angle sweep: each sensorless row that ran without a fault, once per initial rotor angle
  // (metrics only, no files). The acceptance asks for several initial angles; the largest
  // speed error depends on them (the alignment leaves the same rotor position, but the switching
  // events that follow differ), so the report shows the spread, not one sample.
  struct Sweep {
    std::size_t row;
    std::vector<Metrics> m;
    std::vector<std::string> stopped;  // per angle: "" or why the run stopped
  };
  std::vector<Sweep> sweeps;
  if (!initial_angles.empty()) {
    for (std::size_t k = 0; k < rows.size(); ++k) {
      const Row& r = rows[k];
      if (!r.status.empty() || r.angle != "estimated" || !r.m.faults.empty()) continue;
      Sweep sw{k, {}, {}};
      for (const double th : initial_angles) {
        Scenario sc = r.sc;
        sc.theta0_rad = th;
        RunOptions o = opt;
        o.angle = r.angle;
        o.design = r.design;
        o.out_dir.clear();
        o.plot = false;
        o.progress = false;
        try {
          sw.m.push_back(run_scenario(sc, o, app));
          sw.stopped.emplace_back();
          sim_total += sw.m.back().duration_s;
          wall_total += sw.m.back().wall_s;
          ++res.runs_ok;
        } catch (const SimError& e) {
          sw.m.emplace_back();
          sw.stopped.push_back(std::string("RUN STOPPED: ") + e.what());
          ++res.runs_failed;
          std::fprintf(stderr, "hil report: %s (initial angle %g rad): %s\n", r.sc.name.c_str(), th, e.what());
        }
      }
      ReportResult::SweepRow out{r.sc.name, r.design, r.m.max_speed_err_rpm, {}};
      for (std::size_t j = 0; j < sw.m.size(); ++j) out.max_speed_err_rpm.push_back(sw.stopped[j].empty() ? sw.m[j].max_speed_err_rpm : NAN);
      res.sweeps.push_back(std::move(out));
      sweeps.push_back(std::move(sw));
    }
  }
  res.path = (fs::path(opt.out_dir) / "report.md").string();
  std::ofstream md(res.path);
  auto f = [](double v, int prec = 3) {
    if (!std::isfinite(v)) return std::string("—");
    std::ostringstream os;
    os << std::setprecision(prec) << v;
    return os.str();
  };
  md << "# hinf-drive: paper figures vs the emulator\n\n";
  md << "Generated by `hil report`. Each scenario ran cycle by cycle (20 kHz PWM, dead time, 12-bit ADC, "
        "stationary-frame motor with the true angle, one-period computation delay) with the firmware application "
        "linked into `hil`.\n\n";
  md << "Controller: **" << (controller.empty() ? "(no successful run)" : controller) << "** (design and angle source per "
     << "row). Maxima over t ≥ settle time (stated per row), peaks over the whole run; iq − i* against the firmware's "
     << "published i* (probe `i_ref_uA`), else (21) of the scenario reference.\n\n";
  if (controller.rfind("standin", 0) == 0) {
    md << "**Note:** `standin-pi` is the emulator's stand-in controller (PI current and speed loops on the encoder angle), "
          "not the paper's H∞ law: it ignores the design name and has no angle estimator, so these rows validate the "
          "emulator and the scenario inputs, not the paper's claims.\n\n";
  }
  md << "| fig | scenario (design, angle) | paper: max abs(id) | measured max abs(id) A | paper: iq − i* | measured max abs(iq − i*) A | "
        "paper: speed error | measured max speed error rpm (rms) | max abs(angle error) rad | peak phase V / A | faults | settle s |\n";
  md << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Row& r : rows) {
    const Scenario& s = r.sc;
    const Metrics& m = r.m;
    const std::string dir = row_dir(s.name, r.design, r.angle);
    const std::string design = r.design;
    const std::string paper_speed = s.paper_text.empty() ? f(s.paper_max_speed_err_rpm) : s.paper_text;
    if (!r.status.empty()) {
      md << "| " << s.figure << " | " << s.name << " (`" << design << "`, `" << r.angle << "`) | " << f(s.paper_max_abs_id_A)
         << " | — | " << f(s.paper_max_abs_iq_err_A) << " | — | " << paper_speed << " | " << r.status << " | — | — | — | — |\n";
      continue;
    }
    std::string faults = m.faults.empty() ? "none" : std::to_string(m.faults.size()) + ": " + m.faults.front().kind;
    md << "| " << s.figure << " | [" << s.name << "](" << dir << "/plot.png) (`" << m.design << "`, `" << m.angle_source
       << "`, " << m.motor << ") | " << f(s.paper_max_abs_id_A) << " | " << f(m.max_abs_id_A) << " | " << f(s.paper_max_abs_iq_err_A) << " | "
       << f(m.max_abs_iq_err_A) << " | " << paper_speed << " | " << f(m.max_speed_err_rpm, 4) << " ("
       << f(m.rms_speed_err_rpm, 3) << ") | " << (m.angle_published ? f(m.max_abs_angle_err_rad) : "—") << " | "
       << f(m.peak_phase_voltage_V) << " / " << f(m.peak_phase_current_A) << " | " << faults << " | "
       << f(m.settle_time_s) << " |\n";
  }
  if (!initial_angles.empty()) {
    md << "\n## Initial rotor angle\n\nThe rows above start from each scenario's initial rotor angle ([initial] theta_rad, "
          "default 0). Below, every sensorless row that ran without a fault is repeated from each angle of "
          "`--initial-angles`: the largest speed error after the settle time per angle, then the worst and the median "
          "over the angles; the worst max abs(angle error) and voltage-limited share; faults.\n\n";
    md << "| fig | scenario (design) | initial angles rad | max speed error rpm, per angle | worst | median | "
          "worst max abs(angle error) rad | worst voltage-limited % | faults |\n";
    md << "|---|---|---|---|---|---|---|---|---|\n";
    for (const Sweep& sw : sweeps) {
      const Row& r = rows[sw.row];
      std::ostringstream th, per, faults;
      std::vector<double> ok;
      double worst_angle = 0, worst_lim = 0;
      int n_fault = 0;
      for (std::size_t k = 0; k < initial_angles.size(); ++k) {
        th << (k ? ", " : "") << f(initial_angles[k]);
        const Metrics& m = sw.m[k];
        if (!sw.stopped[k].empty()) {
          per << (k ? ", " : "") << "stopped";
          faults << (n_fault++ ? "; " : "") << f(initial_angles[k]) << " rad: " << sw.stopped[k];
          continue;
        }
        per << (k ? ", " : "") << f(m.max_speed_err_rpm, 3);
        if (!m.faults.empty()) {
          faults << (n_fault++ ? "; " : "") << f(initial_angles[k]) << " rad: " << m.faults.front().kind;
          continue;  // a faulted run's speed error is the coast-down, not the law's: not in worst/median
        }
        ok.push_back(m.max_speed_err_rpm);
        worst_angle = std::max(worst_angle, m.max_abs_angle_err_rad);
        worst_lim = std::max(worst_lim, 100.0 * m.voltage_limited_fraction);
      }
      std::sort(ok.begin(), ok.end());
      const double med = ok.empty() ? NAN : (ok.size() % 2 ? ok[ok.size() / 2] : 0.5 * (ok[ok.size() / 2 - 1] + ok[ok.size() / 2]));
      md << "| " << r.sc.figure << " | " << r.sc.name << " (`" << r.design << "`) | " << th.str() << " | " << per.str() << " | "
         << (ok.empty() ? std::string("—") : f(ok.back(), 3)) << " | " << f(med, 3) << " | " << (ok.empty() ? "—" : f(worst_angle))
         << " | " << (ok.empty() ? "—" : f(worst_lim, 2)) << " | " << (n_fault ? std::to_string(n_fault) + ": " + faults.str() : "none")
         << " |\n";
    }
  }
  md << "\nScenario descriptions:\n\n";
  for (const Scenario& s : scs) md << "- **" << s.name << "** (" << fs::path(s.file).filename().string() << "): " << s.description << "\n";
  md << "\nEmulated " << f(sim_total, 4) << " s in " << f(wall_total, 3) << " s of wall time (real-time factor "
     << f(wall_total > 0 ? sim_total / wall_total : 0, 3) << ", including trace output). Runs: " << res.runs_ok << " ok, "
     << res.runs_refused << " not supported by the controller, " << res.runs_failed << " stopped.\n";
  return res;
}

}  // namespace hinf::sim
