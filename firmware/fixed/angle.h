// Binary angle, sine/cosine and square root.
#pragma once

#include <cstdint>

#include "fixed/q.h"

namespace hinf::fx {

// Electrical angle: uint32 binary angle, one turn = 2^32. Addition wraps for free.
using angle_q32 = std::uint32_t;

inline constexpr angle_q32 kAngleQuarter = 0x40000000U;  // 90 deg
inline constexpr angle_q32 kAngleHalf = 0x80000000U;     // 180 deg

// angle + signed increment. Wraps modulo one turn (intended).
constexpr angle_q32 angle_add(angle_q32 theta, std::int32_t delta) {
  return theta + static_cast<std::uint32_t>(delta);
}
// Signed shortest difference a - b in [-2^31, 2^31) (i.e. [-pi, pi)). Wraps (intended).
constexpr std::int32_t angle_diff(angle_q32 a, angle_q32 b) {
  return static_cast<std::int32_t>(a - b);
}
// Radians (as double) -> binary angle. COMPILE TIME ONLY. Wraps modulo one turn.
constexpr angle_q32 angle_from_rad(double rad) {
  constexpr double kTwoPi = 6.283185307179586476925286766559;
  double turns = rad / kTwoPi;
  turns -= static_cast<double>(static_cast<std::int64_t>(turns));
  if (turns < 0.0) turns += 1.0;
  return static_cast<angle_q32>(static_cast<std::uint64_t>(turns * 4294967296.0 + 0.5));
}

struct SinCos {
  q31 sin;
  q31 cos;
};

// sin and cos of a binary angle, both Q1.31. 256-entry table + third-order Taylor expansion
// about the nearest entry; max abs error ~2^-30 (bound asserted by tests: <= 2^-20).
// Rounding: to nearest. Overflow: none; results always in the symmetric range (sin(90 deg) =
// 1 - 2^-31; the reason is in angle.cpp).
SinCos sincos(angle_q32 theta);

// Rotate a (sin, cos) pair by a small angle: returns sincos(theta + delta) given sincos(theta),
// for |delta| <= kRotateSmallMax (2^24 = 1/256 turn, 1.4 deg), with cos(delta) and sin(delta)
// from their Taylor series to d^2 and d^3 (truncation <= 1.6e-8 at the limit). Q1.31 in and out.
// Rounds to nearest. Saturates to the symmetric range. Precondition violated -> use sincos().
// Cheaper than sincos(): for the computation-delay advance of inverse Park.
inline constexpr std::int32_t kRotateSmallMax = std::int32_t{1} << 24;
SinCos rotate_small(SinCos sc, std::int32_t delta);

// floor(sqrt(v)) for any uint64; exact. Overflow: none (result < 2^32).
std::uint32_t isqrt64(std::uint64_t v);

// sqrt of a Q1.31 value x >= 0 -> Q1.31. Rounds down (floor). Negative x -> 0. Never overflows.
q31 sqrt_q31(q31 x);

// |(a, b)| = sqrt(a^2 + b^2), Q1.31 in and out. Rounds down. Saturates at 1 - 2^-31.
q31 hypot_q31(q31 a, q31 b);

}  // namespace hinf::fx
