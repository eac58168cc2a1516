// End-of-run metrics (see run_metrics.h).
#include "run_metrics.h"

namespace hinf::sim {

void MetricsAccumulator::finish(const Emulator& emu) {
  Metrics& mt = mt_;
  mt.peak_phase_voltage_V = std::sqrt(peak_v2_);
  if (emu.watchdog_fired()) mt.faults.push_back({emu.watchdog_time_s(), "watchdog: emulated IWDG expired, outputs forced off", "watchdog"});
  mt.iq_ref_source = iref_from_probe_ ? "firmware probe i_ref_uA" : "scenario reference through (21), nominal motor";
  mt.rms_speed_err_rpm = n_e_ ? std::sqrt(sum_e2_ / static_cast<double>(n_e_)) : 0;
  mt.voltage_limited_fraction = n_run_ ? static_cast<double>(n_limited_) / static_cast<double>(n_run_) : 0;
  mt.peak_phase_current_A = emu.peak_abs_phase_current_A();
  mt.gates_on_at_end = hal::host::regs().moe;
  // energy balance: electrical input against copper loss, friction, load work and the change of
  // stored (magnetic + kinetic) energy
  const PlantState& x = emu.state();
  mt.energy_in_J = x.e_in_J;
  const double out = x.e_cu_J + x.e_fric_J + x.e_load_J + emu.magnetic_energy_J() + emu.kinetic_energy_J() - e0_J_;
  const double scale = std::max({std::fabs(x.e_in_J), x.e_cu_J, 1e-12});
  mt.energy_balance_rel_err = (x.e_in_J - out) / scale;
  if (mt.controller.empty()) mt.controller = "(did not answer 'id')";
}

}  // namespace hinf::sim
