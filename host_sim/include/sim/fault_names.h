// Names of the faults a run can end in: the firmware's fault codes (the `code=<n>` of its
// `fault ...` line, FaultCode of the firmware application, by its enumerator name) and the two
// the emulator observes itself (hardware break trip, emulated watchdog expiry). Used by the
// scenario's [expect] fault and by the run's outcome (sim/outcome.h).
#pragma once

#include <cstddef>
#include <string>

namespace hinf::sim {

// Index = the firmware's fault code; "none" = 0.
inline constexpr const char* kFaultNames[] = {
    "none",          "overcurrent",     "bus_overvoltage", "bus_undervoltage", "offset_out_of_range",
    "break_input",   "gates_refused",   "stall",           "open_phase",       "table_check",
    "watchdog",      "command_timeout", "loss_of_sync",    "phase_sum",        "overspeed",
    "bus_sensor_stuck", "bus_implausible",
};
inline constexpr std::size_t kFaultNameCount = sizeof kFaultNames / sizeof kFaultNames[0];

// The name of firmware fault code `code`; "code <n>" for a code this table does not know.
inline std::string fault_name(int code) {
  if (code >= 0 && static_cast<std::size_t>(code) < kFaultNameCount) return kFaultNames[code];
  return "code " + std::to_string(code);
}

inline bool is_fault_name(const std::string& s) {
  for (const char* n : kFaultNames) {
    if (s == n) return true;
  }
  return false;
}

// "none, overcurrent, ..." for messages.
inline std::string fault_name_list() {
  std::string r;
  for (const char* n : kFaultNames) r += (r.empty() ? "" : ", ") + std::string(n);
  return r;
}

}  // namespace hinf::sim
