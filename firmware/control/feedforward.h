// Feedforward from the speed reference: the virtual current reference i* of (21), its time
// derivative, and the voltage feedforward of the two designs.
//
//   i*      = (J/KT) ((F/J) omega* + d omega*/dt) = (F omega* + J omega*') / KT          (21)
//   di*/dt  = (F omega*' + J omega*'') / KT
//   paper   (22)/(23) without the H-infinity terms u and without the kd/kq feedback terms (those
//           belong to the paper's current controllers, control law part 3):
//             v_d = -L p omega* i_q                      (decoupling, measured i_q)
//             v_q = R i* + phi p omega* + L p omega* i_d + L di*/dt
//   robust  (control/robust_law.h): v_d = R I0 - L p omega* i*,
//                               v_q = R i* + phi p omega* + L p omega* I0 + L di*/dt
// p omega* is the electrical speed; the paper writes the back-EMF as phi omega_r with p = 1, the
// same for this motor.
//
// Formats: omega*, omega*', omega*'' as RefSample (reference.h); currents in per unit of the
// firmware's current base I_base (Q1.31, q31); voltages in per unit of the voltage base V_base
// (Q1.31); di*/dt in Q15.16 A/s. The bases come from the board (units/per_unit.h) and are passed to
// the compile-time coefficient builder together with the motor constants (motor/motor_config.h).
// Coefficients are block floating point (mantissa + shift chosen at compile time); the firmware
// never computes a scale at run time.
#pragma once

#include <cstdint>

#include "control/reference.h"
#include "fixed/q.h"
#include "foc/transforms.h"

namespace hinf::ctl {

// value = m * 2^-shift, |m| in [2^29, 2^30) (or 0), shift 1..62.
struct Coef {
  std::int32_t m;
  std::uint8_t shift;
};

// double -> Coef. COMPILE TIME ONLY. ok = false when |v| >= 2^29 (needs shift < 1).
struct CoefBuild {
  Coef c;
  bool ok;
};
constexpr CoefBuild make_coef(double v) {
  if (v == 0.0) return CoefBuild{Coef{0, 1U}, true};
  const double a = v < 0.0 ? -v : v;
  int shift = 0;
  double scaled = a;
  while (scaled < 536870912.0 && shift < 62) {  // 2^29
    scaled *= 2.0;
    ++shift;
  }
  while (scaled >= 1073741824.0 && shift > 0) {  // 2^30
    scaled /= 2.0;
    --shift;
  }
  if (shift < 1 || scaled >= 1073741824.0) return CoefBuild{Coef{0, 1U}, false};
  const auto m = static_cast<std::int32_t>(scaled + 0.5);
  return CoefBuild{Coef{v < 0.0 ? -m : m, static_cast<std::uint8_t>(shift)}, true};
}
// Coef -> double (tests and compile-time checks).
constexpr double coef_value(Coef c) {
  double v = static_cast<double>(c.m);
  for (unsigned k = 0; k < c.shift; ++k) v /= 2.0;
  return v;
}
// x * coef -> int32: round(x * m / 2^shift). Rounds to nearest (ties up). Saturates to q31.
// A compile-time coefficient with shift >= 30 (and |m| < 2^30, as make_coef builds) is below 1
// in magnitude: then |x m| / 2^shift <= 2^31 - 2 for every int32 x, the saturation can never act,
// and the product is rounded without it (the same value, fewer instructions).
// CALLED IN INTERRUPT CONTEXT.
constexpr std::int32_t apply(std::int32_t x, Coef c) {
  if (__builtin_constant_p(c.shift) && __builtin_constant_p(c.m) && c.shift >= 30U && c.shift <= 62U &&
      c.m > -(1 << 30) && c.m < (1 << 30)) {
    return static_cast<std::int32_t>(fx::rshift_round(std::int64_t{x} * c.m, c.shift));
  }
  return fx::mul_shift(x, c.m, c.shift);
}


// Motor constants and the per-unit bases (compile time, SI units).
struct FeedforwardParams {
  double R_ohm, L_H, phi_Wb, F_Nms, J_kgm2, KT_NmPerA;
  int pole_pairs;
  double i_base_A;  // current of 1.0 in q31
  double v_base_V;  // voltage of 1.0 in q31
};

struct FeedforwardCoeffs {
  Coef iref_per_w;     // i* (pu) per omega Q16:   F / (KT I_base) * 2^31 / 2^16
  Coef iref_per_dw;    // i* (pu) per domega Q12:  J / (KT I_base) * 2^31 / 2^12
  Coef di_per_dw;      // di*/dt (Q16 A/s) per domega Q12:  F / KT * 2^16 / 2^12
  Coef di_per_d2w;     // di*/dt (Q16 A/s) per d2omega Q8:  J / KT * 2^16 / 2^8
  Coef v_per_i;        // v (pu) per i (pu):  R I_base / V_base
  Coef v_per_w;        // v (pu) per omega Q16: p phi / V_base * 2^31 / 2^16
  Coef v_per_wi;       // v (pu) per (omega Q16 * i pu >> 31): p L I_base / V_base * 2^31 / 2^16
  Coef v_per_di;       // v (pu) per di/dt Q16 A/s:  L / V_base * 2^31 / 2^16
  bool ok;
};

constexpr FeedforwardCoeffs make_feedforward_coeffs(const FeedforwardParams& m) {
  const double two31 = 2147483648.0;
  const double p = static_cast<double>(m.pole_pairs);
  const CoefBuild b[8] = {
      make_coef(m.F_Nms / (m.KT_NmPerA * m.i_base_A) * two31 / 65536.0),
      make_coef(m.J_kgm2 / (m.KT_NmPerA * m.i_base_A) * two31 / 4096.0),
      make_coef(m.F_Nms / m.KT_NmPerA * 65536.0 / 4096.0),
      make_coef(m.J_kgm2 / m.KT_NmPerA * 65536.0 / 256.0),
      make_coef(m.R_ohm * m.i_base_A / m.v_base_V),
      make_coef(p * m.phi_Wb / m.v_base_V * two31 / 65536.0),
      make_coef(p * m.L_H * m.i_base_A / m.v_base_V * two31 / 65536.0),
      make_coef(m.L_H / m.v_base_V * two31 / 65536.0),
  };
  bool ok = m.KT_NmPerA > 0.0 && m.i_base_A > 0.0 && m.v_base_V > 0.0;
  for (const CoefBuild& x : b) ok = ok && x.ok;
  return FeedforwardCoeffs{b[0].c, b[1].c, b[2].c, b[3].c, b[4].c, b[5].c, b[6].c, b[7].c, ok};
}

struct CurrentRef {
  fx::q31 i_ref_pu;          // i*, Q1.31 of I_base
  std::int32_t di_ref_Q16_Aps;  // di*/dt, Q15.16 A/s
};

// omega (Q16 rad/s) * i (Q1.31 pu) -> Q16 rad/s*pu. Rounds to nearest. Saturates.
// CALLED IN INTERRUPT CONTEXT.
inline std::int32_t w_times_i(std::int32_t w_Q16, fx::q31 i_pu) {
  return fx::sat_q31(fx::rshift_round(std::int64_t{w_Q16} * i_pu, 31U));
}

// The functions below are inline so that, called with a constexpr FeedforwardCoeffs
// (control/motor_ff.h kMotorFeedforward), every coefficient and shift is a compile-time constant
// (about 3x fewer Cortex-M4 instructions than with run-time shifts).

// (21) and its derivative. Q formats above. Rounds to nearest per product (i*: <= 2 LSB +
// 2^-30 relative). Saturates. CALLED IN INTERRUPT CONTEXT.
inline CurrentRef current_reference(const RefSample& r, const FeedforwardCoeffs& c) {
  const fx::q31 i = fx::add_sat(apply(r.omega_Q16_radps, c.iref_per_w), apply(r.domega_Q12_radps2, c.iref_per_dw));
  const std::int32_t di = fx::add_sat(apply(r.domega_Q12_radps2, c.di_per_dw), apply(r.d2omega_Q8_radps3, c.di_per_d2w));
  return CurrentRef{i, di};
}

// Voltage feedforward of the paper design (see top). i_meas: measured dq currents (pu).
// Q1.31 of V_base. Rounds to nearest (<= 7 LSB + 2^-30 relative, see the test; 3.7 LSB of it
// from the Q16 rad/s*pu intermediate of the L omega i terms). Saturates.
// CALLED IN INTERRUPT CONTEXT.
inline foc::DQ paper_voltage_ff(const RefSample& r, CurrentRef i_ref, foc::DQ i_meas, const FeedforwardCoeffs& c) {
  const std::int32_t w = r.omega_Q16_radps;
  const fx::q31 vd = fx::neg_sat(apply(w_times_i(w, i_meas.q), c.v_per_wi));
  // the terms are summed exactly in int64 and saturated once
  const std::int64_t vq = std::int64_t{apply(i_ref.i_ref_pu, c.v_per_i)} + apply(w, c.v_per_w) +
                          apply(w_times_i(w, i_meas.d), c.v_per_wi) + apply(i_ref.di_ref_Q16_Aps, c.v_per_di);
  return foc::DQ{vd, fx::sat_q31(vq)};
}

// The current predictor of the dead-time compensation: the dq current (frame of sample k) at the
// centre of the interval the new compare values act in (samples k+1 to k+2; the legs' dead-time
// edges lie around k+1.5), from the motor model L di/dt = v - R i - p w L J i - p phi w (J i =
// (-i_q, i_d)):
//   i(k+1.5) = i(k) + Ts/L [ v_now + v_next / 2 - 1.5 (R i + p w L J i + p phi w) ]
// v_now: the voltage acting during k..k+1 (computed last period); v_next: the new, limited one;
// w: the reference speed omega* (mechanical Q16; the frame speed carries the sensorless law's
// correction noise). Why: the sampled current alone is 1.5 periods late; with the robust law's
// gain that delay turned the dead-time error near a phase current zero into a limit cycle
// (firmware/README.md, "Design notes").
// Coefficients folded at compile time, as mantissas m * 2^-shift with ONE shift for the per-axis
// sum (each |m| < 2^29, shift <= 30: the five terms stay below 2^61 + 4 * 2^60 < 2^63):
//   v:  Ts V_base / (L I_base)  (pu A per pu V; halved for v_next)   r: 1.5 Ts R / L
//   a = 1.5 Ts p w  (the frame's turn over 1.5 periods, Q(shift) from w Q16 by mul_shift)
//   e = 1.5 Ts p phi w / (L I_base)  (pu A, Q1.31 from w Q16 by mul_shift)
struct CurrentPredictor {
  std::int32_t m_v, m_v2, m_r;  // 2^-shift each
  std::uint8_t shift;           // 16..30
  Coef k_a;                     // w Q16 -> a in 2^-shift
  Coef k_e;                     // w Q16 -> e, Q1.31 pu A
  bool ok;
};
constexpr CurrentPredictor make_current_predictor(const FeedforwardParams& m, double f_sample_Hz) {
  CurrentPredictor c{0, 0, 0, 0U, Coef{0, 1U}, Coef{0, 1U}, false};
  if (!(f_sample_Hz > 0.0) || !(m.L_H > 0.0)) return c;
  const double ts = 1.0 / f_sample_Hz, p = static_cast<double>(m.pole_pairs);
  const double kv = ts * m.v_base_V / (m.L_H * m.i_base_A), kr = 1.5 * ts * m.R_ohm / m.L_H;
  const double big = kv > kr ? kv : kr;
  int sh = 30;
  while (sh > 16 && big * static_cast<double>(std::int64_t{1} << sh) >= 536870912.0) --sh;  // |m| < 2^29
  const double sc = static_cast<double>(std::int64_t{1} << sh);
  const auto rnd = [](double x) { return static_cast<std::int32_t>(x < 0 ? x - 0.5 : x + 0.5); };
  const CoefBuild ka = make_coef(1.5 * ts * p * sc / 65536.0);
  const CoefBuild ke = make_coef(1.5 * ts * p * m.phi_Wb / (m.L_H * m.i_base_A) * 2147483648.0 / 65536.0);
  c = CurrentPredictor{rnd(kv * sc), rnd(kv * sc / 2.0), rnd(kr * sc), static_cast<std::uint8_t>(sh), ka.c, ke.c,
                       ka.ok && ke.ok && big * sc < 536870912.0 && kv * sc >= 1048576.0};  // >= 2^20: 1e-6 relative
  return c;
}
// Q1.31 pu in and out. The five terms of an axis are summed exactly in int64 (< 2^63, see above)
// and rounded once (to nearest); a and e round to nearest; i - e saturates; the mantissas are
// within 2^-20 relative of the coefficients. The result saturates. Inline with a constexpr predictor: every shift is
// a compile-time constant. predict_current_inline: the same, inlined into its caller (the ISR body
// of the robust design, where the call's argument structs cost more than the code: isr_icount).
// CALLED IN INTERRUPT CONTEXT.
template <const CurrentPredictor& P>
[[gnu::always_inline]] inline foc::DQ predict_current_inline(foc::DQ i, foc::DQ v_now, foc::DQ v_next, std::int32_t w) {
  constexpr std::int64_t kOne = std::int64_t{1} << P.shift;
  // (fx::pin32: the saturated a and -i_d are multiplied as int32, SMLAL, not as 64-bit pairs)
  const std::int32_t a = fx::pin32(apply(w, P.k_a));  // 1.5 Ts p w in 2^-shift (< 2^29 while 1.5 Ts p |w| < 2^(29 - shift) rad)
  const fx::q31 e = apply(w, P.k_e);       // the back-EMF's current change over 1.5 periods, Q1.31
  const auto axis = [a](fx::q31 i_self, fx::q31 i_other_signed, fx::q31 now, fx::q31 next, fx::q31 emf) {
    std::int64_t acc = std::int64_t{fx::sub_sat(i_self, emf)} * kOne;  // < 2^31 * 2^30 = 2^61
    acc += std::int64_t{now} * P.m_v;                                   // each of the four < 2^60
    acc += std::int64_t{next} * P.m_v2;
    acc -= std::int64_t{i_self} * P.m_r;
    acc += std::int64_t{fx::pin32(i_other_signed)} * a;
    return fx::acc_to_q31(acc, P.shift);
  };
  return foc::DQ{axis(i.d, i.q, v_now.d, v_next.d, 0), axis(i.q, fx::neg_sat(i.d), v_now.q, v_next.q, e)};
}
template <const CurrentPredictor& P>
[[gnu::noinline]] foc::DQ predict_current(foc::DQ i, foc::DQ v_now, foc::DQ v_next, std::int32_t w) {
  return predict_current_inline<P>(i, v_now, v_next, w);
}

// Voltage feedforward of the robust design (see top). i0_pu: holding d current I0 (pu).
// Q1.31 of V_base. Rounds to nearest (<= 7 LSB + 2^-30 relative). Saturates.
// CALLED IN INTERRUPT CONTEXT.
inline foc::DQ robust_voltage_ff(const RefSample& r, CurrentRef i_ref, fx::q31 i0_pu, const FeedforwardCoeffs& c) {
  const std::int32_t w = fx::pin32(r.omega_Q16_radps), i = fx::pin32(i_ref.i_ref_pu), i0 = fx::pin32(i0_pu);
  const fx::q31 vd = fx::sub_sat(apply(i0, c.v_per_i), apply(fx::pin32(w_times_i(w, i)), c.v_per_wi));
  // the terms are summed exactly in int64 and saturated once
  const std::int64_t vq = std::int64_t{apply(i, c.v_per_i)} + apply(w, c.v_per_w) +
                          apply(fx::pin32(w_times_i(w, i0)), c.v_per_wi) + apply(fx::pin32(i_ref.di_ref_Q16_Aps), c.v_per_di);
  return foc::DQ{vd, fx::sat_q31(vq)};
}

}  // namespace hinf::ctl
