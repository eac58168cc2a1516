// Field-oriented-control transforms in Q1.31: Clarke, Park, inverse Park, space-vector
// modulation and the voltage-vector limit. Stateless; CALLED IN INTERRUPT CONTEXT (ISR path).
// Amplitude-invariant convention: |(alpha, beta)| equals the phase amplitude.
#pragma once

#include <cstdint>

#include "fixed/angle.h"
#include "fixed/q.h"

namespace hinf::foc {

using fx::q31;

struct AlphaBeta {
  q31 alpha;
  q31 beta;
};

struct DQ {
  q31 d;
  q31 q;
};

// Timer compare values for the three legs, 0..period_ticks. High side on while the
// centre-aligned counter is below the compare value (PWM mode 1): duty = compare / period.
struct Compare3 {
  std::uint16_t a;
  std::uint16_t b;
  std::uint16_t c;
};

// Clarke, two measured currents (i_c = -i_a - i_b): alpha = a, beta = (a + 2b)/sqrt(3).
// Q1.31 in/out. Rounds to nearest (alpha exact, beta <= 1.26 LSB). Saturates.
// CALLED IN INTERRUPT CONTEXT.
inline AlphaBeta clarke2(q31 i_a, q31 i_b);

// Clarke, three measured currents: alpha = (2a - b - c)/3, beta = (b - c)/sqrt(3); the common
// mode (a + b + c)/3 (sensor offset, noise) is rejected: exactly in beta, to <= 1 LSB in alpha.
// Equals clarke2(a, b) bit for bit when a + b + c = 0. Q1.31. Rounds to nearest (alpha <= 1.5
// LSB, beta <= 1.01 LSB). Saturates. CALLED IN INTERRUPT CONTEXT.
inline AlphaBeta clarke3(q31 i_a, q31 i_b, q31 i_c);

// Park: d = alpha cos + beta sin, q = -alpha sin + beta cos. Q1.31. Rounds to nearest (one
// rounding, 0.5 LSB for the given sc). Saturates. sc must be in the symmetric range (sincos
// guarantees it); ab may hold INT32_MIN. CALLED IN INTERRUPT CONTEXT.
inline DQ park(AlphaBeta ab, fx::SinCos sc);

// Inverse Park: alpha = d cos - q sin, beta = d sin + q cos. Q1.31. Rounds to nearest (0.5 LSB).
// Saturates. Same precondition on sc as park. CALLED IN INTERRUPT CONTEXT.
inline AlphaBeta inv_park(DQ dq, fx::SinCos sc);

struct SvpwmOut {
  Compare3 compare;
  bool clipped;  // a leg's duty left [0, 1]: the vector was beyond the hexagon
};

// Space-vector modulation by min-max zero-sequence injection. v_ab is the phase-voltage vector
// normalised to the DC bus (Q1.31, 1.0 = v_bus); linear range |v| <= 1/sqrt(3).
// duty_x = 1/2 + v_x - (max + min)/2, clipped to [0, 1]; compare_x = round(duty_x * period).
// The linear range is the hexagon max - min <= 1: radius 1/sqrt(3) at the edge midpoints
// (30 + 60k deg), 2/3 at the vertices (the active vectors, 0 + 60k deg).
// Rounds to nearest, ties up (zero vector -> (period + 1) / 2; |error| <= 0.5 + 5e-5 ticks).
// Saturates (clips) and reports it. CALLED IN INTERRUPT CONTEXT.
SvpwmOut svpwm(AlphaBeta v_ab, std::uint16_t period_ticks);

struct VoltageLimitOut {
  DQ v;
  bool limited;  // the request was outside the circle: for anti-windup
};

// Limit (d, q) to the circle of radius v_max (Q1.31, > 0) with d-axis priority:
// d = clamp(d, +-v_max), q = clamp(q, +-sqrt(v_max^2 - d^2)). Rounds down (sqrt): the result is
// never outside the circle and at most 1 LSB inside it. limited == (d^2 + q^2 > v_max^2), exact.
// Never overflows. v_max <= 0 gives the zero vector. CALLED IN INTERRUPT CONTEXT (the square
// root, a 31-step loop, runs only when the request is outside the circle with |d| < v_max).
VoltageLimitOut limit_voltage(DQ v, q31 v_max);

// ---- definitions of the inline transforms ----------------------------------------------------
// Inline because the ISR calls each once per period: out of line, each call costs the call, the
// argument and result structs through memory (results > 4 bytes are returned via the stack) and
// a register save, about 15 Cortex-M4 instructions on top of the arithmetic.
namespace detail {
// Quantised at compile time (round to nearest); transforms.cpp asserts the values.
inline constexpr std::int32_t kInvSqrt3Q31 = fx::q31_from_double(0.57735026918962576451);  // 1/sqrt(3): 1239850262 (-0.253)
inline constexpr std::int32_t kTwoThirdsQ31 = fx::q31_from_double(2.0 / 3.0);  // 1431655765 (-1/3)
inline constexpr std::int32_t kThirdQ31 = fx::q31_from_double(1.0 / 3.0);      // 715827883 (+1/3)
constexpr q31 sym(q31 v) { return v < fx::kQ31Min ? fx::kQ31Min : v; }  // INT32_MIN -> -1 + 2^-31
}  // namespace detail

// alpha = a (exact; INT32_MIN -> kQ31Min); beta = round((a*K + 2*b*K) / 2^31), K = 1/sqrt(3) in
// Q1.31. |sum| <= 3 * 2^31 * K < 2^63: no int64 overflow. Q1.31, round to nearest, saturates.
// CALLED IN INTERRUPT CONTEXT.
inline AlphaBeta clarke2(q31 i_a, q31 i_b) {
  const std::int64_t acc = std::int64_t{i_a} * detail::kInvSqrt3Q31 + 2 * (std::int64_t{i_b} * detail::kInvSqrt3Q31);
  return AlphaBeta{detail::sym(i_a), fx::acc_to_q31(acc, 31U)};
}

// alpha = round((a*K23 - b*K13 - c*K13) / 2^31), beta = round((b - c)*K / 2^31) in int64;
// |alpha acc| <= 2^31 (K23 + 2 K13) < 2^63. Q1.31, round to nearest, saturates. The common mode
// enters beta not at all and alpha by K23 - 2 K13 = -1: at most 1 LSB. CALLED IN INTERRUPT CONTEXT.
inline AlphaBeta clarke3(q31 i_a, q31 i_b, q31 i_c) {
  std::int64_t acc_alpha = std::int64_t{i_a} * detail::kTwoThirdsQ31;
  acc_alpha -= std::int64_t{i_b} * detail::kThirdQ31;
  acc_alpha -= std::int64_t{i_c} * detail::kThirdQ31;
  std::int64_t acc_beta = std::int64_t{i_b} * detail::kInvSqrt3Q31;
  acc_beta -= std::int64_t{i_c} * detail::kInvSqrt3Q31;
  return AlphaBeta{fx::acc_to_q31(acc_alpha, 31U), fx::acc_to_q31(acc_beta, 31U)};
}

// d = round((alpha cos + beta sin) / 2^31), q = round((beta cos - alpha sin) / 2^31). Q1.31,
// round to nearest, saturates. sc in the symmetric range (sincos guarantees it) keeps each sum
// < 2^63 even for INT32_MIN inputs. CALLED IN INTERRUPT CONTEXT.
inline DQ park(AlphaBeta ab, fx::SinCos sc) {
  // (pin32: 32 x 32 multiplies of clarke3's saturated results, the same values)
  const std::int32_t alpha = fx::pin32(ab.alpha), beta = fx::pin32(ab.beta);
  const std::int64_t acc_d = fx::mac(std::int64_t{alpha} * sc.cos, beta, sc.sin);
  const std::int64_t acc_q = std::int64_t{beta} * sc.cos - std::int64_t{alpha} * sc.sin;
  return DQ{fx::acc_to_q31(acc_d, 31U), fx::acc_to_q31(acc_q, 31U)};
}

// alpha = round((d cos - q sin) / 2^31), beta = round((d sin + q cos) / 2^31). Q1.31, round to
// nearest, saturates; same int64 bound as park. CALLED IN INTERRUPT CONTEXT.
inline AlphaBeta inv_park(DQ dq, fx::SinCos sc) {
  const std::int64_t acc_alpha = std::int64_t{dq.d} * sc.cos - std::int64_t{dq.q} * sc.sin;
  const std::int64_t acc_beta = fx::mac(std::int64_t{dq.d} * sc.sin, dq.q, sc.cos);
  return AlphaBeta{fx::acc_to_q31(acc_alpha, 31U), fx::acc_to_q31(acc_beta, 31U)};
}

}  // namespace hinf::foc
