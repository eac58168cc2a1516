// Fixed-point core: Q1.31 / Q1.15 signals, saturating arithmetic, rounding shifts.
//
// Conventions (docs: firmware/README.md, "Numeric conventions"):
//  * q31 is Q1.31 (value = raw / 2^31), q15 is Q1.15 (value = raw / 2^15).
//  * Ranges are SYMMETRIC: [-(2^31-1), 2^31-1] and [-(2^15-1), 2^15-1]. Every saturating
//    routine clamps to the symmetric range, so negation can never overflow. The raw value
//    INT32_MIN / INT16_MIN is accepted as input and treated as -1.0 (it saturates on output).
//  * "round" means round to nearest, ties toward +infinity: add 2^(n-1), then arithmetic shift.
//  * int64 accumulation: a product of two int32 is exact in int64; sums are the caller's bound.
// Every routine states its Q format, rounding and overflow in one line. All are constexpr (but
// pin32 and sat_q31_fast, written for code generation) and header-only so the same code is
// bit-exact on the host and on the Cortex-M.
//
// Trapping debug mode (host preset `host-trap`, CMake option HINF_TRAP_OVERFLOW): the build adds
// -fsanitize=signed-integer-overflow,shift with traps and defines HINF_FX_CHECK=1, with which the
// helpers below also trap when a documented precondition fails (a rounding add or an accumulation
// that would wrap int64, a shift count outside its range) instead of relying on the caller's
// bound. HINF_FX_CHECK is a debug switch, not a target switch: it defaults to 0, and then every
// check is `if (0 && ...)`, which compiles to nothing (the generated code is unchanged).
#pragma once

#include <cstdint>

#ifndef HINF_FX_CHECK
#define HINF_FX_CHECK 0
#endif

namespace hinf::fx {

namespace detail {
inline constexpr bool kFxCheck = HINF_FX_CHECK != 0;
// Traps (HINF_FX_CHECK=1 only) when `ok` is false. Never evaluated in constant expressions that
// hold (a false check there is a compile error, which is what it should be).
constexpr void fx_check(bool ok) {
  if (kFxCheck && !ok) __builtin_trap();
}
// a + b representable in int64 (no wrap).
constexpr bool add_fits(std::int64_t a, std::int64_t b) {
  return b >= 0 ? a <= INT64_MAX - b : a >= INT64_MIN - b;
}
}  // namespace detail

using q31 = std::int32_t;  // Q1.31 signal
using q15 = std::int16_t;  // Q1.15 signal

inline constexpr q31 kQ31Max = 2147483647;   //  1 - 2^-31
inline constexpr q31 kQ31Min = -2147483647;  // -1 + 2^-31 (symmetric)
inline constexpr q15 kQ15Max = 32767;
inline constexpr q15 kQ15Min = -32767;
inline constexpr q31 kQ31Half = 1073741824;  // 0.5

// int64 -> q31. Clamp to the symmetric range. Overflow: saturates.
constexpr q31 sat_q31(std::int64_t v) {
  return v > kQ31Max ? kQ31Max : (v < kQ31Min ? kQ31Min : static_cast<q31>(v));
}

// int32 -> q15. Clamp to the symmetric range. Overflow: saturates.
constexpr q15 sat_q15(std::int32_t v) {
  return v > kQ15Max ? kQ15Max : (v < kQ15Min ? kQ15Min : static_cast<q15>(v));
}

// Arithmetic right shift of int64 by n (1..62) with rounding to nearest, ties up.
// Overflow: none for |v| <= 2^63 - 2^(n-1) (the caller's bound); exact otherwise.
constexpr std::int64_t rshift_round(std::int64_t v, unsigned n) {
  detail::fx_check(n >= 1U && n <= 62U && detail::add_fits(v, std::int64_t{1} << (n - 1U)));
  return (v + (std::int64_t{1} << (n - 1U))) >> n;
}

// q31 + q31 -> q31. Exact sum, then saturates to the symmetric range. (As sat_q31 of the int64
// sum, computed in 32 bits: an overflow has the sign of a; -2^31 is the only other clamp.)
constexpr q31 add_sat(q31 a, q31 b) {
  q31 r = 0;
  if (__builtin_add_overflow(a, b, &r)) return a < 0 ? kQ31Min : kQ31Max;
  return r < kQ31Min ? kQ31Min : r;
}
// q31 - q31 -> q31. Exact difference, then saturates (32-bit form as add_sat).
constexpr q31 sub_sat(q31 a, q31 b) {
  q31 r = 0;
  if (__builtin_sub_overflow(a, b, &r)) return a < 0 ? kQ31Min : kQ31Max;
  return r < kQ31Min ? kQ31Min : r;
}
// -q31 -> q31. Exact; INT32_MIN saturates to +max.
constexpr q31 neg_sat(q31 a) { return a < kQ31Min ? kQ31Max : -a; }
// |q31| -> q31. Exact; INT32_MIN saturates to +max.
constexpr q31 abs_sat(q31 a) { return a < 0 ? neg_sat(a) : a; }

// q15 + q15 -> q15, saturates.   q15 - q15 -> q15, saturates.   -q15 -> q15, saturates.
constexpr q15 add_sat(q15 a, q15 b) { return sat_q15(std::int32_t{a} + b); }
constexpr q15 sub_sat(q15 a, q15 b) { return sat_q15(std::int32_t{a} - b); }
constexpr q15 neg_sat(q15 a) { return sat_q15(-std::int32_t{a}); }

// int64 accumulator holding a value scaled by 2^shift -> q31: round(acc / 2^shift) (shift 1..62,
// ties up), saturates; the rounding add as rshift_round. Equals sat_q31(rshift_round(acc, shift)).
// For a compile-time shift < 32 the rounded accumulator r is compared with the scaled bounds
// (floor(r / 2^s) < m <=> r < m 2^s) and the quotient is the low word of r >> shift: on
// Cortex-M4 two 64-bit compares and two shifts instead of the 64-bit quotient and its clamp. (A
// run-time shift keeps the quotient form: variable 64-bit shifts of the bounds cost more.)
constexpr q31 acc_to_q31(std::int64_t acc, unsigned shift) {
  const std::int64_t r = acc + (std::int64_t{1} << (shift - 1U));
  if (__builtin_constant_p(shift) && shift < 32U) {
    const std::int64_t scale = std::int64_t{1} << shift;
    if (r >= (std::int64_t{kQ31Max} + 1) * scale) return kQ31Max;  // quotient >= 2^31
    if (r < std::int64_t{kQ31Min} * scale) return kQ31Min;          // quotient <= -2^31
    return static_cast<q31>(r >> shift);
  }
  return sat_q31(r >> shift);
}

// Q1.31 x Q1.31 -> Q1.31. Rounds to nearest (ties up). Saturates (only -1 x -1 can overflow).
constexpr q31 mul_q31(q31 a, q31 b) { return acc_to_q31(std::int64_t{a} * b, 31U); }

// Q1.15 x Q1.15 -> Q1.15. Rounds to nearest (ties up). Saturates.
constexpr q15 mul_q15(q15 a, q15 b) {
  return sat_q15(static_cast<std::int32_t>(rshift_round(std::int32_t{a} * b, 15U)));
}

// Q1.31 x Q1.15 -> Q1.31. Rounds to nearest (ties up). Saturates.
constexpr q31 mul_q31_q15(q31 a, q15 b) {
  return sat_q31(rshift_round(std::int64_t{a} * b, 15U));
}

// General mixed-format product: round(a * b / 2^shift), shift 1..62. Used for block-floating-
// point gains (mantissa + per-entry shift). Rounds to nearest (ties up). Saturates to q31.
constexpr q31 mul_shift(std::int32_t a, std::int32_t b, unsigned shift) {
  detail::fx_check(shift >= 1U && shift <= 62U);
  return acc_to_q31(std::int64_t{a} * b, shift);
}

// First-order low-pass step: y + (x - y) / 2^shift. Any Q format (x and y alike); the arithmetic
// shift rounds toward -inf (a bias of under one LSB of 2^-shift); the difference is exact in
// int64, the result saturates to q31.
constexpr q31 lowpass_q31(q31 y, std::int32_t x, unsigned shift) {
  return sat_q31(y + ((std::int64_t{x} - y) >> shift));
}

// Multiply-accumulate: acc + a*b, exact in int64 (SMLAL on Cortex-M4).
// Overflow: wraps in int64 only beyond 2^63; each full-scale product is < 2^62, so up to two
// full-scale terms, or more of smaller magnitude, are exact. The caller documents its bound.
constexpr std::int64_t mac(std::int64_t acc, std::int32_t a, std::int32_t b) {
  detail::fx_check(detail::add_fits(acc, std::int64_t{a} * b));
  return acc + std::int64_t{a} * b;
}

// q31 << n (0..31) -> q31. Exact when it fits; saturates otherwise.
constexpr q31 shl_sat(q31 v, unsigned n) {
  detail::fx_check(n <= 31U);
  return sat_q31(static_cast<std::int64_t>(static_cast<std::uint64_t>(std::int64_t{v}) << n));
}

// q31 >> n (1..31) with rounding to nearest (ties up). Never overflows.
constexpr q31 shr_round(q31 v, unsigned n) {
  detail::fx_check(n >= 1U && n <= 31U);
  return static_cast<q31>(rshift_round(v, n));
}

// Q1.15 -> Q1.31. Exact.
constexpr q31 q15_to_q31(q15 v) { return static_cast<q31>(static_cast<std::uint32_t>(std::int32_t{v}) << 16U); }
// Q1.31 -> Q1.15. Rounds to nearest (ties up). Saturates.
constexpr q15 q31_to_q15(q31 v) {
  return sat_q15(static_cast<std::int32_t>(rshift_round(v, 16U)));
}

// Identity on an int32 (no instruction; not constexpr: for run-time code only). The empty asm
// statement keeps the value in one 32-bit register, so that the compiler multiplies a saturated
// result as a sign-extended int32 (SMULL/SMLAL) instead of the 64-bit pair it was saturated
// from (a 64 x 32 multiply). A compile-time constant is left as it is (it folds). Exact.
inline std::int32_t pin32(std::int32_t v) {
  if (__builtin_constant_p(v)) return v;
  asm("" : "+r"(v));
  return v;
}

// int64 -> q31, saturating to the symmetric range: the value of sat_q31, tested as "the high
// word is the sign of the low word" (on Cortex-M4 one compare and branch on the fast path instead
// of two 64-bit compares), the result pinned to one 32-bit register as pin32 (a later product is
// a 32 x 32 one). Not constexpr: for run-time code only. Overflow: saturates.
inline q31 sat_q31_fast(std::int64_t v) {
  if (__builtin_constant_p(v)) return sat_q31(v);
  const auto lo = static_cast<std::int32_t>(static_cast<std::uint32_t>(static_cast<std::uint64_t>(v)));
  const auto hi = static_cast<std::int32_t>(v >> 32);
  std::int32_t x = lo;
  if (__builtin_expect(hi != (lo >> 31) || lo == kQ31Min - 1, 0)) x = v < 0 ? kQ31Min : kQ31Max;
  asm("" : "+r"(x));
  return x;
}

// ---- compile-time conversions (constants and tables only; never called at run time) ----

// double -> Q with `frac_bits` fractional bits in int32. Rounds to nearest (ties away from 0).
// Saturates to the symmetric int32 range. COMPILE TIME ONLY: use in constexpr initialisers.
constexpr std::int32_t from_double(double x, unsigned frac_bits) {
  double scaled = x;
  for (unsigned i = 0; i < frac_bits; ++i) scaled *= 2.0;
  const double r = scaled >= 0.0 ? scaled + 0.5 : scaled - 0.5;
  if (r >= 2147483647.0) return kQ31Max;
  if (r <= -2147483647.0) return kQ31Min;
  return static_cast<std::int32_t>(r);  // truncation toward zero after +-0.5: round half away
}
// double -> q31 (COMPILE TIME ONLY). Rounds to nearest, saturates.
constexpr q31 q31_from_double(double x) { return from_double(x, 31U); }
// double -> q15 (COMPILE TIME ONLY). Rounds to nearest, saturates.
constexpr q15 q15_from_double(double x) { return sat_q15(from_double(x, 15U)); }

}  // namespace hinf::fx
