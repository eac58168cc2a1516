// Names of the drive's states, faults and designs, and the fault snapshot latch (sequencer.h).
#include "drive/sequencer.h"
#include "drive/state.h"

namespace hinf::drive {

namespace {
struct FaultInfo {
  FaultCode code;
  const char* name;
  const char* text;
};
constexpr FaultInfo kFaults[kFaultCodeCount] = {
    {FaultCode::none, "none", "none"},
    {FaultCode::overcurrent, "overcurrent", "overcurrent (software)"},
    {FaultCode::bus_overvoltage, "bus_overvoltage", "bus overvoltage"},
    {FaultCode::bus_undervoltage, "bus_undervoltage", "bus undervoltage"},
    {FaultCode::offset_out_of_range, "offset_out_of_range", "current offset out of range"},
    {FaultCode::break_input, "break_input", "break input (hardware trip)"},
    {FaultCode::gates_refused, "gates_refused", "gates refused"},
    {FaultCode::stall, "stall", "stall"},
    {FaultCode::open_phase, "open_phase", "open phase (or current sensor stuck at zero)"},
    {FaultCode::table_check, "table_check", "gain table check failed"},
    {FaultCode::watchdog, "watchdog", "watchdog"},
    {FaultCode::command_timeout, "command_timeout", "command timeout"},
    {FaultCode::loss_of_sync, "loss_of_sync", "loss of synchronism (angle estimate inconsistent with the back-EMF)"},
    {FaultCode::phase_sum, "phase_sum", "phase currents do not sum to zero (a phase shorted to ground, or a current sensor offset or stuck)"},
    {FaultCode::overspeed, "overspeed", "overspeed"},
    {FaultCode::bus_sensor_stuck, "bus_sensor_stuck", "bus voltage sensor stuck (reading unchanged while live)"},
    {FaultCode::bus_implausible, "bus_implausible", "bus voltage reading implausible (the motor's voltage equation disagrees)"},
};
constexpr bool table_in_code_order() {
  for (std::uint8_t k = 0U; k < kFaultCodeCount; ++k) {
    if (static_cast<std::uint8_t>(kFaults[k].code) != k) return false;
  }
  return true;
}
static_assert(table_in_code_order(), "kFaults[k] describes code k");
static_assert(static_cast<std::uint8_t>(FaultCode::bus_implausible) + 1U == kFaultCodeCount, "every code in the table");
}  // namespace

const char* fault_name(FaultCode f) {
  const auto k = static_cast<std::uint8_t>(f);
  return k < kFaultCodeCount ? kFaults[k].name : "unknown";
}

const char* fault_text(FaultCode f) {
  const auto k = static_cast<std::uint8_t>(f);
  return k < kFaultCodeCount ? kFaults[k].text : "unknown";
}

const char* design_text(Design d) {
  switch (d) {
    case Design::pi: return "pi";
    case Design::paper: return "paper";
    case Design::robust: return "robust";
    case Design::paper_without_hinf: return "paper_without_hinf";
    case Design::robust_adapt: return "robust_adapt";
  }
  return "unknown";
}

const char* state_text(DriveState s) {
  switch (s) {
    case DriveState::idle: return "idle";
    case DriveState::offset_cal: return "offset_cal";
    case DriveState::align: return "align";
    case DriveState::run: return "run";
    case DriveState::stop: return "stop";
    case DriveState::fault: return "fault";
    case DriveState::ident: return "ident";
  }
  return "unknown";
}

// CALLED IN INTERRUPT CONTEXT (and from init): after the gates are off, before the code is published.
void latch_fault_snapshot(Drive& d, FaultCode f) {
  FaultSnapshot& s = d.snap;
  const PeriodRecord::Measured& m = d.record.measured;
  s.i_pu[0] = m.i_pu[0];
  s.i_pu[1] = m.i_pu[1];
  s.i_pu[2] = m.i_pu[2];
  s.v_bus_counts = m.v_bus_counts;
  s.state = static_cast<std::uint8_t>(d.isr.state);
  s.omega_Q16 = d.isr.omega_drive_Q16_radps;  // the previous period's: sensorless, the frame speed
  s.n = d.isr.n;
  s.code = static_cast<std::uint8_t>(f);
  const bool posted = d.shared.req_fault.load(std::memory_order_relaxed) == static_cast<std::uint8_t>(f);
  std::atomic_signal_fence(std::memory_order_acquire);
  s.detail = posted ? d.shared.req_detail : d.isr.fault_detail;
  d.shared.req_fault.store(0U, std::memory_order_relaxed);
  d.isr.fault_detail = 0;
}

// CALLED IN INTERRUPT CONTEXT (fault state only): see sequencer.h.
void note_later_fault(Drive& d, FaultCode f, std::uint16_t v_bus_counts) {
  Shared& sh = d.shared;
  const auto code = static_cast<std::uint8_t>(f);
  if (code == sh.fault.load(std::memory_order_relaxed)) return;
  const std::uint8_t n = sh.n_later.load(std::memory_order_relaxed);
  for (std::uint8_t k = 0U; k < n; ++k) {
    if (sh.later[k] == code) return;
  }
  if (n >= Shared::kMaxLaterFaults) return;
  sh.later[n] = code;
  sh.later_v_bus_counts[n] = v_bus_counts;
  sh.n_later.store(static_cast<std::uint8_t>(n + 1U), std::memory_order_release);
}

}  // namespace hinf::drive
