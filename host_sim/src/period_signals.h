// What the runner reads after every PWM period, once, for the metrics and the trace: the true
// rotor-frame currents, the reference, the firmware's published i* and angle estimate (probes),
// and the errors between them. Inline: it runs every period.
#pragma once

#include <cmath>
#include <cstdint>

#include "hal_host/registers.h"
#include "sim/config.h"
#include "sim/emulator.h"

namespace hinf::sim {

inline constexpr double kRpmPerRadPerS = 60.0 / (2.0 * M_PI);

struct PeriodSignals {
  double t_s;
  double i_d_A, i_q_A;   // true rotor frame
  RefSample ref;
  bool have_iref;        // the firmware publishes i* (probe i_ref_uA)
  double i_ref_A;        // the probe, else (21) of the reference on the plant's motor
  bool have_theta_hat;   // the firmware publishes its angle (probe theta_hat_q32)
  double theta_hat_rad;  // [0, 2 pi)
  double angle_err_rad;  // theta - theta_hat at the ISR instant, wrapped to [-pi, pi); NaN without the probe
  double speed_err_rpm;
  double v_mag2_V2;      // |v_alpha_beta|^2 of the period-average applied voltage
  double r_hat_ohm, l_hat_H;  // the law's estimates (probes r_hat_mohm, l_hat_nH); NaN when not published
};

// The firmware's probes (the HAL contract's block, hal::g_probes).
inline bool probe_written(hal::Probe p) { return (hal::g_probes.written & (1U << static_cast<unsigned>(p))) != 0U; }
inline std::int32_t probe_value(hal::Probe p) { return hal::g_probes.value[static_cast<std::size_t>(p)]; }

// theta_isr_q32: the true electrical angle at the period's ISR instant (Emulator::theta_isr_q32).
inline PeriodSignals observe_period(const Emulator& emu, const Scenario& sc, std::uint32_t theta_isr_q32, double t) {
  const Motor& mo = sc.motor;
  const PlantState& x = emu.state();
  PeriodSignals s;
  s.t_s = t;
  const double c = emu.cos_theta_e(), sn = emu.sin_theta_e();
  s.i_d_A = x.i_alpha_A * c + x.i_beta_A * sn;
  s.i_q_A = -x.i_alpha_A * sn + x.i_beta_A * c;
  s.ref = reference(sc, t);
  s.have_iref = probe_written(hal::Probe::i_ref_uA);
  s.i_ref_A = s.have_iref ? probe_value(hal::Probe::i_ref_uA) * 1e-6
                          : (mo.F_Nms * s.ref.omega_rad_s + mo.J_kgm2 * s.ref.domega_rad_s2) / mo.KT_NmPerA;
  s.have_theta_hat = probe_written(hal::Probe::theta_hat_q32);
  const auto th_hat_q32 = static_cast<std::uint32_t>(probe_value(hal::Probe::theta_hat_q32));
  s.theta_hat_rad = th_hat_q32 * (2 * M_PI / 4294967296.0);
  // the binary-angle difference wraps to [-pi, pi)
  s.angle_err_rad = s.have_theta_hat ? static_cast<std::int32_t>(theta_isr_q32 - th_hat_q32) * (2 * M_PI / 4294967296.0) : NAN;
  s.speed_err_rpm = (x.omega_rad_s - s.ref.omega_rad_s) * kRpmPerRadPerS;
  s.r_hat_ohm = probe_written(hal::Probe::r_hat_mohm) ? probe_value(hal::Probe::r_hat_mohm) * 1e-3 : NAN;
  s.l_hat_H = probe_written(hal::Probe::l_hat_nH) ? probe_value(hal::Probe::l_hat_nH) * 1e-9 : NAN;
  s.v_mag2_V2 = emu.v_alpha_avg_V() * emu.v_alpha_avg_V() + emu.v_beta_avg_V() * emu.v_beta_avg_V();
  return s;
}

}  // namespace hinf::sim
