// The encoder law of the RUN state (design `pi`, angle source `true`; bring-up and the reference
// the H-infinity designs are compared with): speed PI on the measured speed plus the feedforward
// i* of (21), dq current PI loops with the robust design's voltage feedforward (I0 = 0:
// v_d = -L p w* iq_cmd, v_q = R iq_cmd + phi p w* + L di*/dt). Implements control/law.h.
//
// Tuning (compile time, from the motor file): current loops kp = L wc, ki = R wc (pole-zero
// cancellation, closed-loop bandwidth wc = 2 pi 800 rad/s, well inside the 20 kHz loop with its
// 1.5-period delay); speed loop kp = J ws / KT, ki = kp ws / 4 (ws = 2 pi 150 rad/s).
// Anti-windup: conditional integration (no integration in a period whose output was limited).
// Header-only (inline), so the ISR inlines the law.
// Formats: Q1.31 per unit (units/per_unit.h); integrators int64 with 16 extra fractional bits
// (Q1.47 per unit), so a small error still integrates (ki Ts is about 0.07 pu/pu per period).
#pragma once

#include <cstdint>

#include "control/law.h"
#include "control/motor_ff.h"
#include "motor/motor_config.h"
#include "units/per_unit.h"

namespace hinf::ctl {

namespace pi_detail {
constexpr double kTwoPi = 6.283185307179586476925286766559;
constexpr double kTs_s = 1.0 / board::f_pwm_Hz;
constexpr double kWc_radps = kTwoPi * 800.0;  // current-loop bandwidth
constexpr double kWs_radps = kTwoPi * 150.0;  // speed-loop bandwidth

// Compile-time coefficient or a build error.
constexpr Coef coef(double v) { return make_coef(v).c; }
constexpr bool coef_ok(double v) { return make_coef(v).ok; }

// Current PI in per unit: kp [pu V / pu A] = L wc I_base / V_base; ki Ts likewise with R, times
// 2^16 for the Q1.47 integrator.
constexpr double kKp = motor::L_H * kWc_radps * pu::kIBase_A / pu::kVBase_V;
constexpr double kKiTs16 = motor::R_ohm * kWc_radps * kTs_s * pu::kIBase_A / pu::kVBase_V * 65536.0;
// Speed PI: iq [pu] per omega error [Q16 rad/s]: J ws / KT / I_base * 2^31 / 2^16.
constexpr double kKpw = motor::J_kgm2 * kWs_radps / motor::KT_NmPerA / pu::kIBase_A * 32768.0;
constexpr double kKiwTs16 = kKpw * kWs_radps / 4.0 * kTs_s * 65536.0;
static_assert(coef_ok(kKp) && coef_ok(kKiTs16) && coef_ok(kKpw) && coef_ok(kKiwTs16), "PI gains fit a Coef");
static_assert(coef(kKiTs16).shift > 1U && coef(kKiwTs16).shift > 1U, "integrator gains keep a positive shift");
constexpr Coef kKpC = coef(kKp), kKiC = coef(kKiTs16), kKpwC = coef(kKpw), kKiwC = coef(kKiwTs16);
constexpr fx::q31 kIqMax_pu = pu::amps_pu(board::i_max_A);

// Q1.47 integrator -> Q1.31: round(x / 2^16), saturates.
constexpr fx::q31 integ_q31(std::int64_t x) { return fx::acc_to_q31(x, 16U); }
// x += e * coef (in Q1.47): e * m / 2^shift with 16 extra bits; clamps to +-1.0 pu (Q1.47).
constexpr std::int64_t integrate(std::int64_t x, std::int32_t e, Coef c) {
  const std::int64_t lim = std::int64_t{fx::kQ31Max} * 65536;
  const std::int64_t y = x + fx::rshift_round(std::int64_t{e} * c.m, c.shift);
  return y > lim ? lim : (y < -lim ? -lim : y);
}

}  // namespace pi_detail

class PiLaw {
 public:
  void reset();
  // CALLED IN INTERRUPT CONTEXT.
  fx::angle_q32 park_angle(fx::angle_q32 sensor_q32) {
    theta_q32_ = sensor_q32;
    return sensor_q32;
  }
  // CALLED IN INTERRUPT CONTEXT.
  LawOutput step(const LawInput& in);
  // CALLED IN INTERRUPT CONTEXT.
  void commit(foc::DQ v_applied_pu, bool limited);

  // Current loops only (also used by the ALIGN state): v = kp e + x + v_ff, e = ref - meas.
  // Q1.31 per unit; rounds to nearest; saturates. CALLED IN INTERRUPT CONTEXT.
  foc::DQ current_step(foc::DQ i_ref_pu, foc::DQ i_meas_pu, foc::DQ v_ff_pu);
  // Integrates the last current_step's errors unless limited. CALLED IN INTERRUPT CONTEXT.
  void current_commit(bool limited);

  fx::q31 iq_cmd_pu() const { return iq_cmd_pu_; }

 private:
  std::int64_t x_d_ = 0, x_q_ = 0;  // current integrators, Q1.47 pu
  std::int64_t x_w_ = 0;            // speed integrator, Q1.47 pu (a q current)
  foc::DQ e_{0, 0};                 // last current errors
  std::int32_t e_w_ = 0;            // last speed error, Q16 rad/s
  bool w_sat_ = false;              // speed-loop output clamped in the last step
  fx::q31 iq_cmd_pu_ = 0;
  fx::angle_q32 theta_q32_ = 0U;
};

// Definitions inline (header-only law): the ISR inlines them, so the law's data stay in
// registers instead of passing through LawInput/LawOutput in memory.
inline void PiLaw::reset() { *this = PiLaw{}; }

// CALLED IN INTERRUPT CONTEXT. Q1.31 pu; rounds to nearest; saturates.
inline foc::DQ PiLaw::current_step(foc::DQ i_ref_pu, foc::DQ i_meas_pu, foc::DQ v_ff_pu) {
  e_ = foc::DQ{fx::sub_sat(i_ref_pu.d, i_meas_pu.d), fx::sub_sat(i_ref_pu.q, i_meas_pu.q)};
  // proportional + integral + feedforward summed exactly in int64, saturated once
  const std::int64_t vd = std::int64_t{apply(e_.d, pi_detail::kKpC)} + fx::rshift_round(x_d_, 16U) + v_ff_pu.d;
  const std::int64_t vq = std::int64_t{apply(e_.q, pi_detail::kKpC)} + fx::rshift_round(x_q_, 16U) + v_ff_pu.q;
  return foc::DQ{fx::sat_q31(vd), fx::sat_q31(vq)};
}

// CALLED IN INTERRUPT CONTEXT.
inline void PiLaw::current_commit(bool limited) {
  if (limited) return;
  x_d_ = pi_detail::integrate(x_d_, e_.d, pi_detail::kKiC);
  x_q_ = pi_detail::integrate(x_q_, e_.q, pi_detail::kKiC);
}

// CALLED IN INTERRUPT CONTEXT. Q formats of control/law.h; rounds to nearest; saturates.
inline LawOutput PiLaw::step(const LawInput& in) {
  // speed PI around the feedforward i*
  e_w_ = fx::sub_sat(in.ref.omega_Q16_radps, in.omega_meas_Q16_radps);
  std::int64_t iq = std::int64_t{in.i_ref.i_ref_pu} + apply(e_w_, pi_detail::kKpwC) + pi_detail::integ_q31(x_w_);
  w_sat_ = iq > pi_detail::kIqMax_pu || iq < -pi_detail::kIqMax_pu;
  iq = iq > pi_detail::kIqMax_pu ? pi_detail::kIqMax_pu : (iq < -pi_detail::kIqMax_pu ? -pi_detail::kIqMax_pu : iq);
  iq_cmd_pu_ = static_cast<fx::q31>(iq);
  // voltage feedforward for (id, iq) = (0, iq_cmd) at the reference speed
  const CurrentRef cmd{iq_cmd_pu_, in.i_ref.di_ref_Q16_Aps};
  const foc::DQ v_ff = robust_voltage_ff(in.ref, cmd, 0, kMotorFeedforward);
  const foc::DQ v = current_step(foc::DQ{0, iq_cmd_pu_}, in.i_meas_pu, v_ff);
  const std::int32_t w_e = fx::sat_q31(std::int64_t{in.omega_meas_Q16_radps} * motor::pole_pairs);
  return LawOutput{v, theta_q32_, w_e};
}

// CALLED IN INTERRUPT CONTEXT.
inline void PiLaw::commit(foc::DQ, bool limited) {
  current_commit(limited);
  if (!limited && !w_sat_) x_w_ = pi_detail::integrate(x_w_, e_w_, pi_detail::kKiwC);
}

}  // namespace hinf::ctl
