#include "fixed/angle.h"

#include <array>

namespace hinf::fx {
namespace {

// ---- compile-time table builder (floating point allowed: evaluated by the compiler) ----
constexpr double kPi = 3.141592653589793238462643383280;

// sin(x) for x in [0, pi/2] by its Taylor series (terms until they vanish in double).
constexpr double sin_taylor(double x) {
  double term = x;
  double sum = x;
  for (int k = 1; k < 30; ++k) {
    term *= -x * x / static_cast<double>((2 * k) * (2 * k + 1));
    sum += term;
  }
  return sum;
}

// sin(2*pi*k/256) for k = 0..255, exact to double precision by quarter-wave symmetry.
constexpr double sin_turn256(int k) {
  const int quadrant = k / 64;
  const int r = k % 64;
  const double a = static_cast<double>(r) * (kPi / 128.0);
  const double b = static_cast<double>(64 - r) * (kPi / 128.0);
  switch (quadrant) {
    case 0: return sin_taylor(a);
    case 1: return sin_taylor(b);
    case 2: return -sin_taylor(a);
    default: return -sin_taylor(b);
  }
}

constexpr std::array<q31, 256> make_sin_table() {
  std::array<q31, 256> t{};
  for (int k = 0; k < 256; ++k) t[static_cast<std::size_t>(k)] = q31_from_double(sin_turn256(k));
  return t;
}

// Q1.31 sin table, one turn in 256 steps (1 KiB, flash).
constexpr std::array<q31, 256> kSinTable = make_sin_table();
static_assert(kSinTable[64] == kQ31Max && kSinTable[192] == kQ31Min, "table must be symmetric");
static_assert(kSinTable[0] == 0 && kSinTable[128] == 0, "sin(0) = sin(pi) = 0 exactly");

// pi in Q3.29: converts an angle offset in 2^-32 turns to radians in Q1.31: d = off * pi.
constexpr std::int64_t kPiQ29 = 1686629713;  // round(pi * 2^29)

// High word of an int64 (bits 63..32) as int32: floor(x / 2^32), exact. Spelled through uint64:
// GCC folds an arithmetic `x >> 32` back into a 64-bit operand, and the next product of the
// value then becomes a 64x64 multiply instead of one SMULL/SMLAL.
inline std::int32_t hi32(std::int64_t x) {
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(static_cast<std::uint64_t>(x) >> 32U));
}

// x * 2^n in int32, wrapping (through uint32: no undefined behaviour). Exact when it fits.
inline std::int32_t shl_wrap(std::int32_t x, unsigned n) {
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(x) << n);
}

// 1/3 in Q0.32 as 2 * round(2^31 / 3) = 2 * 715827883 (< 2^31): hi32(x * k) = floor(x * 715827883 / 2^31).
constexpr std::int32_t kThirdQ32 = 1431655766;

}  // namespace

// sin/cos: nearest table entry i (theta's top 8 bits, rounded), offset d in radians, Q1.31,
// |d| <= pi/256. sin(x0+d) = s0 + c0*d - s0*d^2/2 - c0*d^3/6 (+ O(d^4) <= 1e-9), likewise cos.
// Every product is int32 x int32 -> int64 (one SMULL/SMLAL), every rounding a high word: d =
// round(off*pi) = hi32(8 off * pi_Q29 + 2^31), h = round(d^2/2^32), hd = round(h d / 2^31) =
// hi32(2h d + 2^31), t = floor(hd/3) in Q1.31 = hi32(hd * 2^32/3); then
// sin = s0 + round((c0 (d - t) - s0 h) / 2^31) = s0 + hi32(c0 2(d-t) + s0 (-2h) + 2^31), exactly
// round((s0 2^31 + c0 d - s0 h - c0 t) / 2^31), likewise cos. |d| < 2^25, |h| < 2^18, |hd| <
// 2^12: the doubled factors fit int32. Rounds to nearest. Overflow: none, the sums stay in the
// symmetric range: at an entry where sin (cos) is +-1, c0 (s0) is 0 and the correction
// round(-s0 h / 2^31) has the opposite sign of s0 (|.| <= 2^18), so the result stays between 0
// and s0; at every other entry |sin|, |cos| <= cos(pi/256) = 1 - 7.5e-5 and the error is < 1e-8.
// (Checked for all 2^32 angles; tests/unit SinCos.PeakRegionsStayInTheSymmetricRange.)
SinCos sincos(angle_q32 theta) {
  const std::uint32_t idx = (theta + (1U << 23U)) >> 24U;  // nearest entry, 0..255
  // 8 * offset from the entry, offset in [-2^23, 2^23) (2^-32 turn): |8 off| < 2^26 fits.
  const auto off8 = static_cast<std::int32_t>((theta - (idx << 24U)) << 3U);
  const std::int32_t s0 = kSinTable[idx & 255U];
  const std::int32_t c0 = kSinTable[(idx + 64U) & 255U];
  constexpr std::int64_t kHalf = std::int64_t{1} << 31U;  // rounding of a high word
  const std::int32_t d = hi32(std::int64_t{off8} * kPiQ29 + kHalf);  // Q1.31 rad, |d| < 2^25
  const std::int32_t h = hi32(std::int64_t{d} * d + kHalf);          // d^2/2 in Q1.31, < 2^18
  const std::int32_t hd = hi32(std::int64_t{2 * h} * d + kHalf);     // d^3/2, < 2^12
  const std::int32_t t = hi32(std::int64_t{hd} * kThirdQ32);         // d^3/6 (floor)
  const std::int32_t sn2 = 2 * (d - t);   // 2 (d - d^3/6), |.| < 2^26
  const std::int32_t nsn2 = 2 * (t - d);  // -2 (d - d^3/6)
  const std::int32_t nh2 = -2 * h;        // -2 (d^2/2)
  const std::int32_t ds = hi32(std::int64_t{c0} * sn2 + std::int64_t{s0} * nh2 + kHalf);
  const std::int32_t dc = hi32(std::int64_t{s0} * nsn2 + std::int64_t{c0} * nh2 + kHalf);
  return SinCos{s0 + ds, c0 + dc};
}

// d = delta in Q1.31 radians (|d| <= pi/128 < 2^26); cos(d) - 1 = -d^2/2 (truncation d^4/24 <=
// 1.6e-8 at the limit), sin(d) = d - d^3/6 (truncation d^5/120 < 1e-10); then the rotation
// [sin; cos] = [s0 + s0 (c-1) + c0 s; c0 + c0 (c-1) - s0 s], four 32x32 products accumulated in
// int64 and rounded once, as high words like sincos: d = hi32(8 delta pi_Q29 + 2^31), h =
// floor(d^2/2^32), hd = floor(h d/2^31) = hi32(2h d), t = hi32(hd 2^32/3), sin = s0 +
// hi32(c0 2(d-t) + s0 (-2h) + 2^31). Saturates. (Outside the precondition the int32 doublings
// wrap: a wrong result, never undefined behaviour.)
SinCos rotate_small(SinCos sc, std::int32_t delta) {
  const q31 s0 = sc.sin;
  const q31 c0 = sc.cos;
  constexpr std::int64_t kHalf = std::int64_t{1} << 31U;
  const std::int32_t d = hi32(std::int64_t{shl_wrap(delta, 3U)} * kPiQ29 + kHalf);  // Q1.31 rad
  const std::int32_t h = hi32(std::int64_t{d} * d);                                 // d^2/2, < 2^20
  const std::int32_t hd = hi32(std::int64_t{shl_wrap(h, 1U)} * d);                  // d^3/2, < 2^15
  const std::int32_t t = hi32(std::int64_t{hd} * kThirdQ32);                        // d^3/6
  // (t has the sign of d and |t| < |d|: d - t cannot overflow; 0 <= h <= 2^30)
  const std::int32_t sn2 = shl_wrap(d - t, 1U);   // 2 sin(d)
  const std::int32_t nsn2 = shl_wrap(t - d, 1U);  // -2 sin(d)
  const std::int32_t nh2 = shl_wrap(-h, 1U);      // 2 (cos(d) - 1)
  const std::int32_t ds = hi32(std::int64_t{c0} * sn2 + std::int64_t{s0} * nh2 + kHalf);
  const std::int32_t dc = hi32(std::int64_t{s0} * nsn2 + std::int64_t{c0} * nh2 + kHalf);
  return SinCos{add_sat(s0, ds), add_sat(c0, dc)};
}

// 1/sqrt(X) for X = (k + 0.5)/32, k = 8..31, in UQ2.30: the Newton start of isqrt64.
constexpr double rsqrt_newton(double x) {
  double y = 1.0;  // Newton on 1/sqrt from 1.0 converges for X in [1/4, 1)
  for (int i = 0; i < 60; ++i) y = y * (3.0 - x * y * y) / 2.0;
  return y;
}
constexpr std::array<std::uint32_t, 24> make_rsqrt_table() {
  std::array<std::uint32_t, 24> t{};
  for (int k = 8; k < 32; ++k) {
    const double x = (static_cast<double>(k) + 0.5) / 32.0;
    t[static_cast<std::size_t>(k - 8)] = static_cast<std::uint32_t>(rsqrt_newton(x) * 1073741824.0 + 0.5);
  }
  return t;
}
constexpr std::array<std::uint32_t, 24> kRsqrtTable = make_rsqrt_table();

// floor(sqrt(v)), exact. Normalise v by an even shift to m in [2^62, 2^64); X = top word / 2^32
// in [1/4, 1); Y = 1/sqrt(X) from a 24-entry table (2^-5) and three Newton steps in UQ2.30
// (2^-29); r = X*Y*2^32 = sqrt(m) within a few units, shifted back; then an exact integer fix-up.
// No division. Overflow: none (result < 2^32).
std::uint32_t isqrt64(std::uint64_t v) {
  if (v == 0U) return 0U;
  const auto e = static_cast<unsigned>(__builtin_clzll(v)) & ~1U;  // even normalising shift
  const std::uint64_t m = v << e;
  const auto x = static_cast<std::uint32_t>(m >> 32U);  // [2^30, 2^32)
  std::uint32_t y = kRsqrtTable[(x >> 27U) - 8U];
  for (int i = 0; i < 3; ++i) {
    const auto xy = static_cast<std::uint32_t>((std::uint64_t{x} * y) >> 32U);    // X*Y,   UQ2.30
    const auto xyy = static_cast<std::uint32_t>((std::uint64_t{xy} * y) >> 30U);  // X*Y^2, UQ2.30
    y = static_cast<std::uint32_t>((std::uint64_t{y} * (3221225472U - xyy)) >> 31U);
  }
  const std::uint64_t r64 = ((std::uint64_t{x} * y) >> 30U) >> (e >> 1U);  // sqrt(m) / 2^(e/2)
  // the fix-up in uint32 (r <= 2^32 - 1): each square is one UMULL
  std::uint32_t r = r64 > 0xFFFFFFFFU ? 0xFFFFFFFFU : static_cast<std::uint32_t>(r64);
  while (std::uint64_t{r} * r > v) --r;
  while (r < 0xFFFFFFFFU && std::uint64_t{r + 1U} * (r + 1U) <= v) ++r;
  return r;
}

// sqrt(x / 2^31) * 2^31 = sqrt(x * 2^31): floor, exact.
q31 sqrt_q31(q31 x) {
  if (x <= 0) return 0;
  return static_cast<q31>(isqrt64(static_cast<std::uint64_t>(x) << 31U));
}

// sqrt((a^2 + b^2) / 2^62) * 2^31 = sqrt(a^2 + b^2): floor; a^2 + b^2 < 2^63 fits uint64.
q31 hypot_q31(q31 a, q31 b) {
  const std::uint64_t aa = static_cast<std::uint64_t>(std::int64_t{a} * a);
  const std::uint64_t bb = static_cast<std::uint64_t>(std::int64_t{b} * b);
  const std::uint32_t r = isqrt64(aa + bb);
  return r > static_cast<std::uint32_t>(kQ31Max) ? kQ31Max : static_cast<q31>(r);
}

}  // namespace hinf::fx
