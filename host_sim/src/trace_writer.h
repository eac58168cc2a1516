// trace.csv: one row every `decimation` PWM periods, the columns named in kTraceColumns (the
// header row; readers find a column by its name).
#pragma once

#include <cstdint>
#include <fstream>
#include <string>

#include "period_signals.h"
#include "sim/emulator.h"

namespace hinf::sim {

inline constexpr const char* kTraceColumns[] = {
    "t_s",       "omega_rpm",     "omega_ref_rpm", "omega_ref_fw_rpm", "speed_err_rpm", "omega_hat_rpm", "i_a_A",   "i_b_A",     "i_c_A",
    "i_alpha_A", "i_beta_A",      "i_d_A",         "i_q_A",         "i_ref_A",       "iq_err_A", "theta_rad", "theta_hat_rad",
    "angle_err_rad", "v_alpha_V", "v_beta_V",      "v_d_V",         "v_q_V",         "v_bus_V", "load_Nm",   "R_ohm",
    "L_H",       "F_Nms",         "gates_on",      "v_limited",     "R_hat_ohm",     "L_hat_H",
};
inline constexpr std::size_t kTraceColumnCount = sizeof kTraceColumns / sizeof kTraceColumns[0];

class TraceWriter {
 public:
  // Creates out_dir and writes the header; throws ConfigError when the file cannot be written.
  TraceWriter(const std::string& out_dir, int decimation, const Motor& plant_motor);
  // The row of period k (0-based) if k is a multiple of the decimation.
  void period(std::uint64_t k, const PeriodSignals& s, const Emulator& emu) {
    if (k % decimation_ == 0) row(s, emu);
  }
  // Flushes and closes the file (the destructor does too).
  void close() { csv_.close(); }

 private:
  void row(const PeriodSignals& s, const Emulator& emu);

  std::ofstream csv_;
  std::uint64_t decimation_;
  double R0_ohm_, L0_H_, F0_Nms_;  // the plant's nominal parameters (the trace shows them scaled)
};

}  // namespace hinf::sim
