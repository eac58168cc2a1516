// The run's metrics, accumulated period by period (sim/runner.h: Metrics): maxima and the rms
// after the settle time, peaks over the whole run, the voltage-limited share, the break event;
// at the end the emulator's own records and the energy balance.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "period_signals.h"
#include "sim/emulator.h"
#include "sim/runner.h"

namespace hinf::sim {

class MetricsAccumulator {
 public:
  // Constructed just before the first period: the stored energy of the start is the balance's
  // reference.
  MetricsAccumulator(Metrics& mt, const Emulator& emu)
      : mt_(mt), e0_J_(emu.magnetic_energy_J() + emu.kinetic_energy_J()) {}

  // After every period (inline: it runs every period).
  void add(const PeriodSignals& s, const Emulator& emu) {
    Metrics& mt = mt_;
    if (emu.break_event() && !broke_) {
      broke_ = true;
      mt.faults.push_back({emu.break_time_s(), "break: hardware overcurrent trip, all switches off", "break_input"});
    }
    // peak |v| as the root of the peak |v|^2 (sqrt is monotone and correctly rounded: the same value)
    peak_v2_ = std::max(peak_v2_, s.v_mag2_V2);
    if (s.t_s >= mt.settle_time_s) {
      mt.max_abs_id_A = std::max(mt.max_abs_id_A, std::fabs(s.i_d_A));
      mt.max_abs_iq_err_A = std::max(mt.max_abs_iq_err_A, std::fabs(s.i_q_A - s.i_ref_A));
      mt.max_speed_err_rpm = std::max(mt.max_speed_err_rpm, std::fabs(s.speed_err_rpm));
      if (s.have_theta_hat) mt.max_abs_angle_err_rad = std::max(mt.max_abs_angle_err_rad, std::fabs(s.angle_err_rad));
      sum_e2_ += s.speed_err_rpm * s.speed_err_rpm;
      ++n_e_;
      // voltage limit active (firmware probe user1, RUN only: drive_state 3 is the app's RUN)
      if (probe_written(hal::Probe::user1) && probe_value(hal::Probe::drive_state) == 3) {
        ++n_run_;
        if (probe_value(hal::Probe::user1) == 1) ++n_limited_;
      }
    }
    mt.angle_published = mt.angle_published || s.have_theta_hat;
    iref_from_probe_ = s.have_iref;
  }

  // After the last period: rms, shares, peaks, the watchdog, the energy balance.
  void finish(const Emulator& emu);

 private:
  Metrics& mt_;
  double e0_J_;
  bool broke_ = false;
  bool iref_from_probe_ = false;
  double peak_v2_ = 0;  // peak squared period-average phase voltage
  double sum_e2_ = 0;
  std::uint64_t n_e_ = 0, n_run_ = 0, n_limited_ = 0;
};

}  // namespace hinf::sim
