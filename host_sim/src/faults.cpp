// Fault injection (see sim/faults.h).
#include "sim/faults.h"

#include <cmath>
#include <limits>

#include "hal_host/registers.h"
#include "period_signals.h"

namespace hinf::sim {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// DriveState::fault of firmware/drive/state.h (the probe drive_state carries the code)
constexpr std::int32_t kFirmwareFaultState = 5;

// Software overcurrent level of the firmware (firmware/drive/protections.h: 1.1 x i_max): the
// "condition" of an overcurrent is the first instant a motor phase current (or a shoot-through
// switch current) exceeds it.
double sw_trip_A(const Board& b) { return 1.1 * b.i_max_A; }

}  // namespace

FaultInjector::FaultInjector(const Scenario& sc, Emulator& emu) : sc_(sc), emu_(emu) {
  v_source0_ = sc.v_source_V;
  for (const FaultSpec& f : sc.faults) {
    Live l;
    l.spec = f;
    l.r.kind = f.kind_name;
    l.r.t_inject_s = f.kind == FaultKind::table_corrupt ? 0.0 : f.t_s;
    l.r.t_condition_s = l.r.t_fault_state_s = l.r.t_fault_line_s = l.r.t_gates_off_s = kNaN;
    l.r.latency_periods = l.r.latency_from_condition_periods = l.r.detect_latency_periods = kNaN;
    specs_.push_back(l);
  }
  if (!active()) return;
  // the table corruption acts at boot (before init): measured from t = 0
  for (Live& l : specs_) {
    if (l.spec.kind == FaultKind::table_corrupt) apply(l, 0.0);
  }
  // extra load torque of load_step faults on top of the scenario's load (exact per period)
  auto base = emu_.inputs;
  emu_.inputs = [this, base](double t) {
    PeriodInputs in = base ? base(t) : PeriodInputs{};
    in.load_Nm += extra_load_Nm_;
    return in;
  };
}

std::vector<std::string> FaultInjector::boot_commands() const {
  std::vector<std::string> c;
  for (const Live& l : specs_) {
    if (l.spec.kind == FaultKind::table_corrupt) {
      c.push_back("inject table_bitflip " + std::to_string(l.spec.header_word) + " " + std::to_string(l.spec.bit));
    } else if (l.spec.kind == FaultKind::command_timeout) {
      c.push_back("keepalive " + std::to_string(l.spec.keepalive_ms));
    }
  }
  return c;
}

void FaultInjector::apply(Live& f, double t) {
  const FaultSpec& s = f.spec;
  f.applied = true;
  // measurement window: the latest injected fault
  current_ = static_cast<int>(&f - specs_.data());
  f.r.t_inject_s = s.kind == FaultKind::table_corrupt ? 0.0 : t;
  f.r.gates_were_off = !emu_.gates_on();
  emu_.mark(sw_trip_A(sc_.board));
  switch (s.kind) {
    case FaultKind::phase_short_to_bus: emu_.set_phase_short(s.phase, s.rail_plus, s.r_short_ohm); break;
    case FaultKind::open_phase: emu_.set_open_phase(s.phase); break;
    case FaultKind::bus_sag:
    case FaultKind::bus_surge: {
      // condition: the bus crosses the board's limit (linear ramp from the source voltage)
      const bool sag = s.kind == FaultKind::bus_sag;
      const double lim = sag ? sc_.board.v_bus_min_V : sc_.board.v_bus_max_V;
      const bool crosses = sag ? s.value_V < lim : s.value_V > lim;
      if (crosses) {
        const double frac = (lim - v_source0_) / (s.value_V - v_source0_);
        f.r.t_condition_s = t + (s.ramp_s > 0 ? frac * s.ramp_s : 0.0);
      }
      if (s.ramp_s == 0) emu_.set_source_voltage(s.value_V);
      break;
    }
    case FaultKind::locked_rotor: emu_.set_locked(true); break;
    case FaultKind::load_step: extra_load_Nm_ += s.value_Nm; break;
    case FaultKind::adc_stuck: emu_.set_adc_fault(static_cast<int>(s.channel), 1, s.counts); break;
    case FaultKind::adc_offset: emu_.set_adc_fault(static_cast<int>(s.channel), 2, s.counts); break;
    case FaultKind::phase_short: emu_.set_phase_phase_short(s.phase, s.phase2, s.r_short_ohm); break;
    case FaultKind::adc_drift: emu_.set_adc_fault(static_cast<int>(s.channel), 2, 0); break;  // ramped in before_period
    case FaultKind::encoder_glitch:
      emu_.set_encoder_fault(2, static_cast<std::uint32_t>(static_cast<std::int64_t>(std::llround(s.angle_deg / 360.0 * 4294967296.0))));
      break;
    case FaultKind::encoder_loss: emu_.set_encoder_fault(1, 0U); break;
    case FaultKind::table_corrupt:
    case FaultKind::main_loop_hang:
    case FaultKind::command_timeout: break;  // boot commands / runner side
  }
}

void FaultInjector::end(Live& f) {
  const FaultSpec& s = f.spec;
  f.ended = true;
  switch (s.kind) {
    case FaultKind::bus_sag:
    case FaultKind::bus_surge: emu_.set_source_voltage(v_source0_); break;
    case FaultKind::locked_rotor: emu_.set_locked(false); break;
    case FaultKind::load_step: extra_load_Nm_ -= s.value_Nm; break;
    case FaultKind::encoder_glitch: emu_.set_encoder_fault(0, 0U); break;
    default: break;
  }
}

void FaultInjector::before_period(double t) {
  for (Live& f : specs_) {
    const FaultSpec& s = f.spec;
    if (s.kind == FaultKind::table_corrupt) continue;  // applied at construction
    if (!f.applied && t >= s.t_s - 1e-12) apply(f, t);
    if (!f.applied || f.ended) continue;
    if ((s.kind == FaultKind::bus_sag || s.kind == FaultKind::bus_surge) && s.ramp_s > 0) {
      const double a = std::min(1.0, (t - f.r.t_inject_s) / s.ramp_s);
      emu_.set_source_voltage(v_source0_ + a * (s.value_V - v_source0_));
    }
    if (s.kind == FaultKind::adc_drift) {
      emu_.set_adc_fault(static_cast<int>(s.channel), 2, static_cast<int>(std::lround(s.counts_per_s * (t - f.r.t_inject_s))));
    }
    if (s.duration_s > 0 && t >= f.r.t_inject_s + s.duration_s - 1e-12) end(f);
  }
}

bool FaultInjector::background_allowed(double t) const {
  for (const Live& f : specs_) {
    if (f.spec.kind == FaultKind::main_loop_hang && t >= f.spec.t_s - 1e-12) return false;
  }
  return true;
}

void FaultInjector::after_period(double t, const std::function<void(const std::string&)>& send) {
  if (!active()) return;
  // keep-alive pings (command_timeout): every keepalive_ms / 4 until t_s
  for (const Live& f : specs_) {
    if (f.spec.kind != FaultKind::command_timeout || t >= f.spec.t_s) continue;
    if (t >= next_ping_s_) {
      send("ping");
      next_ping_s_ = t + 0.25e-3 * f.spec.keepalive_ms;
    }
  }
  if (current_ < 0) return;
  Live& f = specs_[static_cast<std::size_t>(current_)];
  // a load that drives the rotor: the condition is the true speed crossing protection.overspeed_rpm
  if (f.spec.kind == FaultKind::load_step && std::isnan(f.r.t_condition_s) && emu_.gates_on() &&
      std::fabs(emu_.state().omega_rad_s) > sc_.board.overspeed_rpm * 6.283185307179586 / 60.0) {
    f.r.t_condition_s = t;
  }
  if (std::isnan(f.r.t_fault_state_s) && probe_written(hal::Probe::drive_state) &&
      probe_value(hal::Probe::drive_state) == kFirmwareFaultState) {
    f.r.t_fault_state_s = t;
  }
}

void FaultInjector::on_line(const std::string& l, double t) {
  if (current_ < 0 || l.rfind("fault ", 0) != 0) return;
  Live& f = specs_[static_cast<std::size_t>(current_)];
  if (l.rfind("fault later ", 0) == 0) {
    f.r.later_lines.push_back(l);
    return;
  }
  if (!f.r.fault_line.empty()) return;
  f.r.fault_line = l;
  f.r.t_fault_line_s = t;
  const std::size_t c = l.find("; code=");
  f.r.fault_text = l.substr(6, c == std::string::npos ? std::string::npos : c - 6);
  if (c != std::string::npos) f.r.fault_code = std::atoi(l.c_str() + c + 7);
  const std::size_t s = l.find(" snapshot ");
  if (s != std::string::npos) f.r.snapshot = l.substr(s + 10);
}

std::vector<FaultResult> FaultInjector::finish() const {
  std::vector<FaultResult> out;
  const double Ts = emu_.Ts_s();
  for (std::size_t k = 0; k < specs_.size(); ++k) {
    FaultResult r = specs_[k].r;
    if (static_cast<int>(k) == current_) {
      r.peak_phase_current_A = emu_.peak_since_mark_A();
      r.peak_switch_current_A = emu_.peak_switch_since_mark_A();
      if (emu_.t_gates_off_since_mark_s() >= 0) r.t_gates_off_s = emu_.t_gates_off_since_mark_s();
      const FaultKind kd = specs_[k].spec.kind;
      if (kd == FaultKind::phase_short_to_bus || kd == FaultKind::phase_short || kd == FaultKind::adc_stuck || kd == FaultKind::adc_offset) {
        if (emu_.t_cross_since_mark_s() >= 0) r.t_condition_s = emu_.t_cross_since_mark_s();
      }
      r.watchdog = emu_.watchdog_fired();
    }
    r.peak_over_trip = r.peak_phase_current_A / sc_.board.i_trip_A;
    if (std::isnan(r.t_condition_s)) {
      const FaultKind kd = specs_[k].spec.kind;
      // conditions without a trip level: the injection itself
      if (kd != FaultKind::bus_sag && kd != FaultKind::bus_surge) r.t_condition_s = r.t_inject_s;
    }
    if (!std::isnan(r.t_gates_off_s)) {
      r.latency_periods = (r.t_gates_off_s - r.t_inject_s) / Ts;
      if (!std::isnan(r.t_condition_s)) r.latency_from_condition_periods = (r.t_gates_off_s - r.t_condition_s) / Ts;
    }
    if (!std::isnan(r.t_fault_state_s)) r.detect_latency_periods = (r.t_fault_state_s - r.t_inject_s) / Ts;
    out.push_back(r);
  }
  return out;
}

}  // namespace hinf::sim
