// metrics.json (see sim/runner.h).
#include <cmath>
#include <iomanip>
#include <sstream>

#include "sim/runner.h"

namespace hinf::sim {
namespace {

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
  if (m.interrupted) {  // stopped by a signal: the metrics cover duration_s of requested_duration_s
    o << "  \"interrupted\": true,\n";
    o << "  \"requested_duration_s\": " << num(m.requested_duration_s) << ",\n";
  }
  o << "  \"wall_time_s\": " << num(m.wall_s) << ",\n";
  o << "  \"cpu_time_s\": " << num(m.cpu_s) << ",\n";
  o << "  \"real_time_factor\": " << num(m.real_time_factor) << "\n";
  o << "}\n";
  return o.str();
}

}  // namespace hinf::sim
