// What motor the firmware's fixed-point paths hold, in two steps so that a run-time loader can
// check what the build checks:
//   motor_coeffs(motor, f_pwm)   the motor's integer coefficients (double -> Coef: the builders of
//                                feedforward.h, the PI tuning of pi_law.h, the current predictor)
//   coeffs_fit(coeffs)           integer-only: every condition the paths' bounds rely on (the
//                                static_asserts of pi_law.h, robust_law.cpp's fast path, the
//                                predictor's ok); the first failing one, naming the motor
//                                constant it comes from
//   motor_fit(motor, f_pwm)      both (COMPILE TIME in the firmware: control/motor_ff.h asserts
//                                it for the compiled-in motor; at run time in tools/hinf_gains,
//                                which also searches the range of the named constant)
// coeffs_fit uses no floating point, so the firmware can run it on coefficients it did not build.
#pragma once

#include <cstdint>

#include "control/feedforward.h"

namespace hinf::ctl {

struct MotorCoeffs {
  FeedforwardCoeffs ff;       // make_feedforward_coeffs
  CoefBuild kp, ki_ts16;      // current PI (pi_law.h): L wc I_base / V_base; R wc Ts I_base / V_base 2^16
  CoefBuild kpw, kiw_ts16;    // speed PI: J ws / KT / I_base 2^15; kpw ws / 4 Ts 2^16
  CurrentPredictor predictor;  // make_current_predictor
};

struct MotorFit {
  bool ok;
  const char* param;  // the motor constant the failing condition depends on (nullptr when ok)
  const char* why;    // the condition, in words
};

// The PI tuning of control/pi_law.h (bandwidths there: current 800 Hz, speed 150 Hz).
inline constexpr double kPiCurrentWc_radps = 6.283185307179586476925286766559 * 800.0;
inline constexpr double kPiSpeedWs_radps = 6.283185307179586476925286766559 * 150.0;

// COMPILE TIME (firmware) or host.
constexpr MotorCoeffs motor_coeffs(const FeedforwardParams& m, double f_pwm_Hz) {
  const double ts = 1.0 / f_pwm_Hz;
  const double kpw = m.J_kgm2 * kPiSpeedWs_radps / m.KT_NmPerA / m.i_base_A * 32768.0;
  return MotorCoeffs{make_feedforward_coeffs(m),
                     make_coef(m.L_H * kPiCurrentWc_radps * m.i_base_A / m.v_base_V),
                     make_coef(m.R_ohm * kPiCurrentWc_radps * ts * m.i_base_A / m.v_base_V * 65536.0),
                     make_coef(kpw),
                     make_coef(kpw * kPiSpeedWs_radps / 4.0 * ts * 65536.0),
                     make_current_predictor(m, f_pwm_Hz)};
}

namespace limits_detail {
// largest |x| with |round(x m / 2^s)| <= 2^31 - 2 (robust_law.cpp's fast path of the feedforward)
constexpr std::int64_t no_sat_bound(Coef c) {
  const std::int64_t m = c.m < 0 ? -std::int64_t{c.m} : std::int64_t{c.m};
  if (m == 0 || c.shift < 1U || c.shift > 31U) return 0;
  return ((std::int64_t{2147483646} << c.shift) - (std::int64_t{1} << (c.shift - 1U))) / m;
}
constexpr bool coef_valid(Coef c) { return c.shift >= 1U && c.shift <= 62U && c.m > -(1 << 30) && c.m < (1 << 30); }
}  // namespace limits_detail

// Integer only. The first failing condition, in the order the firmware's paths use them.
constexpr MotorFit coeffs_fit(const MotorCoeffs& c) {
  using limits_detail::coef_valid;
  using limits_detail::no_sat_bound;
  const FeedforwardCoeffs& f = c.ff;
  if (!f.ok) return MotorFit{false, "F_Nms, J_kgm2, KT_NmPerA, R_ohm, L_H or phi_Wb", "a feedforward coefficient does not fit a 30-bit mantissa"};
  if (!coef_valid(f.v_per_i) || f.v_per_i.shift < 30U)
    return MotorFit{false, "R_ohm", "R I_base / V_base < 1/2 (the R i terms of the feedforward never saturate)"};
  if (!coef_valid(f.v_per_w) || f.v_per_w.shift >= 32U) return MotorFit{false, "phi_Wb", "p phi omega feedforward coefficient shift < 32"};
  if (!coef_valid(f.v_per_wi) || f.v_per_wi.shift >= 32U) return MotorFit{false, "L_H", "p L omega i feedforward coefficient shift < 32"};
  if (!coef_valid(f.v_per_di) || f.v_per_di.shift >= 32U) return MotorFit{false, "L_H", "L di/dt feedforward coefficient shift < 32"};
  const std::int64_t b_w = no_sat_bound(f.v_per_w), b_wi = no_sat_bound(f.v_per_wi) - 1;
  const std::int64_t w_bound = b_w < b_wi ? b_w : b_wi;
  if (!(w_bound > 0 && w_bound < 1073741824))
    return MotorFit{false, "phi_Wb", "fast-path speed bound of the feedforward (p phi and p L I_base terms) inside (0, 2^30)"};
  const std::int64_t b_di = no_sat_bound(f.v_per_di);
  if (!(b_di > 0 && b_di < 2147483647)) return MotorFit{false, "L_H", "fast-path di/dt bound of the feedforward inside (0, 2^31 - 1)"};
  if (!c.kp.ok || !coef_valid(c.kp.c)) return MotorFit{false, "L_H", "current-loop kp = L wc I_base / V_base fits a coefficient"};
  if (!c.ki_ts16.ok || !coef_valid(c.ki_ts16.c) || c.ki_ts16.c.shift <= 1U)
    return MotorFit{false, "R_ohm", "current-loop ki Ts 2^16 fits a coefficient with a shift > 1"};
  if (!c.kpw.ok || !coef_valid(c.kpw.c)) return MotorFit{false, "J_kgm2", "speed-loop kp = J ws / KT fits a coefficient"};
  if (!c.kiw_ts16.ok || !coef_valid(c.kiw_ts16.c) || c.kiw_ts16.c.shift <= 1U)
    return MotorFit{false, "J_kgm2", "speed-loop ki Ts 2^16 fits a coefficient with a shift > 1"};
  if (!c.predictor.ok) return MotorFit{false, "L_H", "dead-time current predictor: Ts V_base / (L I_base) and 1.5 Ts R / L fit its mantissas"};
  return MotorFit{true, nullptr, nullptr};
}

constexpr MotorFit motor_fit(const FeedforwardParams& m, double f_pwm_Hz) {
  if (!(m.R_ohm > 0.0)) return MotorFit{false, "R_ohm", "positive"};
  if (!(m.L_H > 0.0)) return MotorFit{false, "L_H", "positive"};
  if (!(m.phi_Wb > 0.0)) return MotorFit{false, "phi_Wb", "positive"};
  if (!(m.J_kgm2 > 0.0)) return MotorFit{false, "J_kgm2", "positive"};
  if (!(m.F_Nms >= 0.0)) return MotorFit{false, "F_Nms", "not negative"};
  if (!(m.KT_NmPerA > 0.0)) return MotorFit{false, "KT_NmPerA", "positive"};
  if (m.pole_pairs < 1) return MotorFit{false, "pole_pairs", "at least 1"};
  return coeffs_fit(motor_coeffs(m, f_pwm_Hz));
}

}  // namespace hinf::ctl
