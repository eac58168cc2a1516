// Names of the drive's states, faults and designs, and the fault snapshot latch (sequencer.h).
#include "drive/sequencer.h"
#include "drive/state.h"

namespace hinf::drive {

const char* fault_text(FaultCode f) {
  switch (f) {
    case FaultCode::none: return "none";
    case FaultCode::overcurrent: return "overcurrent (software)";
    case FaultCode::bus_overvoltage: return "bus overvoltage";
    case FaultCode::bus_undervoltage: return "bus undervoltage";
    case FaultCode::offset_out_of_range: return "current offset out of range";
    case FaultCode::break_input: return "break input (hardware trip)";
    case FaultCode::gates_refused: return "gates refused";
    case FaultCode::stall: return "stall";
    case FaultCode::open_phase: return "open phase (or current sensor stuck at zero)";
    case FaultCode::table_check: return "gain table check failed";
    case FaultCode::watchdog: return "watchdog";
    case FaultCode::command_timeout: return "command timeout";
    case FaultCode::loss_of_sync: return "loss of synchronism (angle estimate inconsistent with the back-EMF)";
  }
  return "unknown";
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
  const bool posted = d.shared.req_fault.load(std::memory_order_relaxed) == static_cast<std::uint8_t>(f);
  std::atomic_signal_fence(std::memory_order_acquire);
  s.detail = posted ? d.shared.req_detail : d.isr.fault_detail;
  d.shared.req_fault.store(0U, std::memory_order_relaxed);
  d.isr.fault_detail = 0;
}

}  // namespace hinf::drive
