// Block floating point for the main loop's identification arithmetic (firmware/app/identify.cpp):
// a value m * 2^e with an int32 mantissa normalised to 2^29 <= |m| < 2^30 (or m = 0), so sums of
// products of Q1.31 signals over thousands of periods, resistances in ohm and inertias in kg m^2
// share one type without a scale chosen per quantity. Integer operations only (no float at run
// time); constants come from `bfp_const` in constant expressions (COMPILE TIME ONLY).
// MAIN LOOP ONLY: the divisions are 64-bit (the images' own __aeabi_ldivmod), never in the ISR.
// Every operation rounds to nearest (ties away from zero on the magnitude) and keeps 30 bits;
// exponents are int and never overflow for the magnitudes used (|e| < 2^20 by construction).
#pragma once

#include <cstdint>

namespace hinf::fx {

struct Bfp {
  std::int32_t m = 0;  // 0 or 2^29 <= |m| < 2^30
  int e = 0;           // value = m * 2^e
};

// int64 v * 2^e -> Bfp; rounds to nearest (30 significant bits).
Bfp bfp(std::int64_t v, int e = 0);
Bfp bfp_mul(Bfp a, Bfp b);
// a / b; b = 0 -> 0 (callers check plausibility before dividing).
Bfp bfp_div(Bfp a, Bfp b);
Bfp bfp_add(Bfp a, Bfp b);
inline Bfp bfp_neg(Bfp a) { return Bfp{-a.m, a.e}; }
inline Bfp bfp_sub(Bfp a, Bfp b) { return bfp_add(a, bfp_neg(b)); }
inline Bfp bfp_abs(Bfp a) { return Bfp{a.m < 0 ? -a.m : a.m, a.e}; }
// sqrt of a >= 0 (a < 0 -> 0); rounds down in the last bit.
Bfp bfp_sqrt(Bfp a);
// natural logarithm of a > 0 (a <= 0 -> 0): ln(m 2^-29) by the atanh series (|z| <= 1/3, 12 terms,
// truncation < 2^-36) plus (e + 29) ln 2.
Bfp bfp_ln(Bfp a);
// -1, 0, +1 and comparison (a < b).
inline int bfp_sign(Bfp a) { return a.m > 0 ? 1 : (a.m < 0 ? -1 : 0); }
inline bool bfp_lt(Bfp a, Bfp b) { return bfp_sign(bfp_sub(a, b)) < 0; }
// round(a * 2^frac) saturated to [-2^62, 2^62].
std::int64_t bfp_to_fixed(Bfp a, int frac);
// Decimal digits of a for printing: a ~= digits * 10^exp10 with 10^(n-1) <= |digits| < 10^n
// (digits = 0 for a = 0), n in 1..9.
void bfp_decimal(Bfp a, int n, std::int32_t& digits, int& exp10);

// COMPILE TIME ONLY: a double as Bfp (for constants in constant expressions).
constexpr Bfp bfp_const(double v) {
  if (v == 0.0) return Bfp{};
  const bool neg = v < 0.0;
  double a = neg ? -v : v;
  int e = 0;
  while (a >= 1073741824.0) a /= 2.0, ++e;  // 2^30
  while (a < 536870912.0) a *= 2.0, --e;    // 2^29
  auto m = static_cast<std::int64_t>(a + 0.5);
  if (m >= 1073741824) m /= 2, ++e;
  return Bfp{static_cast<std::int32_t>(neg ? -m : m), e};
}

}  // namespace hinf::fx
