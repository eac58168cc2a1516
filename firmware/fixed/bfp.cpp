// Block floating point (bfp.h). MAIN LOOP ONLY.
#include "fixed/bfp.h"

#include "fixed/angle.h"

namespace hinf::fx {

namespace {
constexpr std::int64_t kHi = std::int64_t{1} << 30;
// |v| as uint64 without overflow at INT64_MIN.
std::uint64_t mag(std::int64_t v) { return v < 0 ? static_cast<std::uint64_t>(-(v + 1)) + 1U : static_cast<std::uint64_t>(v); }
}  // namespace

// Shift the magnitude into [2^29, 2^30), rounding to nearest when bits drop.
Bfp bfp(std::int64_t v, int e) {
  if (v == 0) return Bfp{};
  const bool neg = v < 0;
  std::uint64_t u = mag(v);
  const int lz = __builtin_clzll(u);  // u < 2^(64 - lz)
  int sh = (64 - lz) - 30;            // bits above 30
  if (sh > 0) {
    u = (u + (std::uint64_t{1} << (sh - 1))) >> sh;
    e += sh;
    if (u >= static_cast<std::uint64_t>(kHi)) u >>= 1, ++e;  // the rounding carried (u = 2^30 exactly)
  } else if (sh < 0) {
    u <<= -sh;
    e += sh;
  }
  const auto m = static_cast<std::int32_t>(u);
  return Bfp{neg ? -m : m, e};
}

Bfp bfp_mul(Bfp a, Bfp b) { return bfp(std::int64_t{a.m} * b.m, a.e + b.e); }

Bfp bfp_div(Bfp a, Bfp b) {
  if (b.m == 0 || a.m == 0) return Bfp{};
  // (|a| 2^32) / |b| in [2^31, 2^33): 32+ bits of quotient, the remainder rounds it
  const std::uint64_t n = static_cast<std::uint64_t>(a.m < 0 ? -a.m : a.m) << 32U;
  const auto d = static_cast<std::uint64_t>(b.m < 0 ? -b.m : b.m);
  std::uint64_t q = n / d;
  if ((n % d) * 2U >= d) ++q;
  const bool neg = (a.m < 0) != (b.m < 0);
  const auto qs = static_cast<std::int64_t>(q);
  return bfp(neg ? -qs : qs, a.e - b.e - 32);
}

Bfp bfp_add(Bfp a, Bfp b) {
  if (a.m == 0) return b;
  if (b.m == 0) return a;
  // align to the larger exponent with 30 guard bits (int64 holds 2^30 * 2^31)
  const int e = a.e > b.e ? a.e : b.e;
  auto align = [e](Bfp x) -> std::int64_t {
    const int d = e - x.e;  // >= 0
    const std::int64_t v = std::int64_t{x.m} * (std::int64_t{1} << 30);  // (a multiply: m may be negative)
    if (d == 0) return v;
    if (d > 61) return 0;
    return (v + (std::int64_t{1} << (d - 1))) >> d;
  };
  return bfp(align(a) + align(b), e - 30);
}

Bfp bfp_sqrt(Bfp a) {
  if (a.m <= 0) return Bfp{};
  // m 2^e with e even: sqrt(m 2^32) 2^((e - 32)/2), sqrt(m 2^32) in [2^30.5, 2^31)
  std::uint64_t u = static_cast<std::uint64_t>(a.m) << 32U;
  int e = a.e - 32;
  if (e & 1) u <<= 1U, --e;
  return bfp(static_cast<std::int64_t>(isqrt64(u)), e / 2);
}

Bfp bfp_ln(Bfp a) {
  if (a.m <= 0) return Bfp{};
  constexpr Bfp kLn2 = bfp_const(0.69314718055994530942);
  // y = m / 2^29 in [1, 2): ln y = 2 atanh(z), z = (y - 1) / (y + 1) in [0, 1/3)
  const Bfp y{a.m, -29};
  const Bfp one = bfp(1);
  const Bfp z = bfp_div(bfp_sub(y, one), bfp_add(y, one));
  const Bfp z2 = bfp_mul(z, z);
  Bfp term = z, sum = z;
  for (int k = 1; k < 12; ++k) {
    term = bfp_mul(term, z2);
    sum = bfp_add(sum, bfp_div(term, bfp(2 * k + 1)));
  }
  return bfp_add(bfp_mul(bfp(2), sum), bfp_mul(bfp(a.e + 29), kLn2));
}

std::int64_t bfp_to_fixed(Bfp a, int frac) {
  if (a.m == 0) return 0;
  const int sh = a.e + frac;  // value * 2^frac = m * 2^sh
  constexpr std::int64_t kMax = std::int64_t{1} << 62;
  if (sh >= 32) return a.m < 0 ? -kMax : kMax;
  if (sh >= 0) return std::int64_t{a.m} * (std::int64_t{1} << sh);
  if (sh < -40) return 0;
  const std::int64_t v = std::int64_t{a.m};
  return v >= 0 ? (v + (std::int64_t{1} << (-sh - 1))) >> -sh : -((-v + (std::int64_t{1} << (-sh - 1))) >> -sh);
}

void bfp_decimal(Bfp a, int n, std::int32_t& digits, int& exp10) {
  digits = 0;
  exp10 = 0;
  if (a.m == 0) return;
  if (n < 1) n = 1;
  if (n > 9) n = 9;
  std::int32_t lo = 1;
  for (int k = 1; k < n; ++k) lo *= 10;
  const Bfp blo = bfp(lo), bhi = bfp(std::int64_t{lo} * 10);
  const Bfp ten = bfp(10);
  Bfp x = bfp_abs(a);
  // scale by powers of ten into [lo, 10 lo); each step is one rounding of 30 bits
  while (bfp_lt(x, blo)) x = bfp_mul(x, ten), --exp10;
  while (!bfp_lt(x, bhi)) x = bfp_div(x, ten), ++exp10;
  std::int64_t d = bfp_to_fixed(x, 0);
  if (d >= std::int64_t{lo} * 10) d /= 10, ++exp10;
  digits = static_cast<std::int32_t>(a.m < 0 ? -d : d);
}

}  // namespace hinf::fx
