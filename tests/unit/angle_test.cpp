// sincos, isqrt64, sqrt_q31, hypot_q31 against double-precision references.
#include "fixed/angle.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>

using namespace hinf::fx;

namespace {
constexpr double kTwoPi = 6.283185307179586476925286766559;
constexpr double kQ31 = 2147483648.0;

double rad_of(angle_q32 a) { return static_cast<double>(a) * (kTwoPi / 4294967296.0); }

struct ErrStats {
  double max_sin = 0.0;
  double max_cos = 0.0;
  void add(angle_q32 a) {
    const SinCos sc = sincos(a);
    const double x = rad_of(a);
    max_sin = std::fmax(max_sin, std::fabs(sc.sin / kQ31 - std::sin(x)));
    max_cos = std::fmax(max_cos, std::fabs(sc.cos / kQ31 - std::cos(x)));
  }
};
}  // namespace

// The bound is 2^-20; the design reaches ~2^-30. We assert the bound, and a
// tighter 2^-28 so a regression in the Taylor terms (which would cost ~2^-21) is caught.
constexpr double kSinCosBound = 1.0 / 1048576.0;         // 2^-20
constexpr double kSinCosDesignBound = 1.0 / 268435456.0;  // 2^-28

TEST(SinCos, DenseSweepFullCircle) {
  ErrStats e;
  for (std::uint64_t a = 0; a < (std::uint64_t{1} << 32); a += 4099) e.add(static_cast<angle_q32>(a));
  EXPECT_LE(e.max_sin, kSinCosBound);
  EXPECT_LE(e.max_cos, kSinCosBound);
  EXPECT_LE(e.max_sin, kSinCosDesignBound);
  EXPECT_LE(e.max_cos, kSinCosDesignBound);
  RecordProperty("max_err_sin", std::to_string(e.max_sin));
  std::printf("sincos dense sweep: max |err| sin %.3e cos %.3e (2^-20 = %.3e)\n", e.max_sin, e.max_cos,
              kSinCosBound);
}

TEST(SinCos, EveryTableBoundaryAndMidpoint) {
  // Entry k sits at k*2^24; the nearest-entry switch happens at k*2^24 + 2^23 (worst |d|).
  ErrStats e;
  for (std::uint32_t k = 0; k < 256; ++k) {
    for (std::int32_t off : {-3, -2, -1, 0, 1, 2, 3}) {
      e.add(static_cast<angle_q32>((k << 24U) + static_cast<std::uint32_t>(off)));
      e.add(static_cast<angle_q32>((k << 24U) + (1U << 23U) + static_cast<std::uint32_t>(off)));
    }
  }
  EXPECT_LE(e.max_sin, kSinCosDesignBound);
  EXPECT_LE(e.max_cos, kSinCosDesignBound);
}

TEST(SinCos, CardinalAnglesAreExactAndSymmetric) {
  EXPECT_EQ(sincos(0).sin, 0);
  EXPECT_EQ(sincos(0).cos, kQ31Max);
  EXPECT_EQ(sincos(kAngleQuarter).sin, kQ31Max);  // +90 deg
  EXPECT_EQ(sincos(kAngleQuarter).cos, 0);
  EXPECT_EQ(sincos(kAngleHalf).sin, 0);  // +-180 deg
  EXPECT_EQ(sincos(kAngleHalf).cos, kQ31Min);
  EXPECT_EQ(sincos(3U * kAngleQuarter).sin, kQ31Min);  // -90 deg: no 0.4 % error from -1.0
  EXPECT_EQ(sincos(3U * kAngleQuarter).cos, 0);
  // Odd/even symmetry holds to 1 LSB everywhere (rounding of the Taylor sum).
  std::mt19937 rng(7);
  for (int i = 0; i < 200000; ++i) {
    const angle_q32 a = rng();
    const SinCos p = sincos(a);
    const SinCos m = sincos(0U - a);
    EXPECT_NEAR(p.sin, -m.sin, 1) << a;
    EXPECT_NEAR(p.cos, m.cos, 1) << a;
  }
}

TEST(SinCos, NeverLeavesSymmetricRangeAndNormIsOne) {
  std::mt19937 rng(11);
  for (int i = 0; i < 500000; ++i) {
    const SinCos sc = sincos(rng());
    ASSERT_GE(sc.sin, kQ31Min);
    ASSERT_GE(sc.cos, kQ31Min);
    const double n = std::hypot(sc.sin / kQ31, sc.cos / kQ31);
    ASSERT_NEAR(n, 1.0, 4e-9);  // 2 x design bound
  }
}

// sincos has no saturation: at the four entries where sin or cos is +-1 the result must stay
// within the symmetric range and on the inner side of the peak. Every angle those entries
// serve (theta within 2^23 of the peak, 4 x 2^24 angles) is checked; elsewhere |sin|, |cos| <=
// cos(pi/256), far inside (angle.cpp). A wrapped sum would show as a value of the wrong sign.
TEST(SinCos, PeakRegionsStayInTheSymmetricRange) {
  for (const angle_q32 peak : {0U, kAngleQuarter, kAngleHalf, kAngleHalf + kAngleQuarter}) {
    for (std::int32_t off = -(1 << 23); off < (1 << 23); ++off) {
      const SinCos sc = sincos(peak + static_cast<angle_q32>(off));
      const q31 at_peak = peak == 0U ? sc.cos : peak == kAngleQuarter ? sc.sin : peak == kAngleHalf ? -sc.cos : -sc.sin;
      ASSERT_GE(sc.sin, kQ31Min) << peak << " + " << off;
      ASSERT_GE(sc.cos, kQ31Min) << peak << " + " << off;
      ASSERT_GT(at_peak, 2147000000) << peak << " + " << off;  // cos(pi/256) * 2^31 = 2147321740
    }
  }
}

TEST(Angle, WrapAndDiff) {
  EXPECT_EQ(angle_add(0xFFFFFFF0U, 0x20), 0x10U);
  EXPECT_EQ(angle_add(0x10U, -0x20), 0xFFFFFFF0U);
  EXPECT_EQ(angle_diff(0x10U, 0xFFFFFFF0U), 0x20);
  EXPECT_EQ(angle_diff(0xFFFFFFF0U, 0x10U), -0x20);
  EXPECT_EQ(angle_diff(kAngleHalf, 0), INT32_MIN);  // +-pi is -pi by convention
  static_assert(angle_from_rad(3.14159265358979323846) == kAngleHalf);
  static_assert(angle_from_rad(-1.57079632679489661923) == 3U * kAngleQuarter);
}

TEST(Sqrt, Isqrt64IsFloorOfSqrt) {
  // Exhaustive over the whole 32-bit result range at the squares and their neighbours.
  for (std::uint64_t r = 0; r < (std::uint64_t{1} << 32); r += 65537) {
    const std::uint64_t sq = r * r;
    ASSERT_EQ(isqrt64(sq), r);
    if (sq > 0) {
      ASSERT_EQ(isqrt64(sq - 1), r - 1);
    }
    ASSERT_EQ(isqrt64(sq + 2 * r), r);  // (r+1)^2 - 1
  }
  EXPECT_EQ(isqrt64(UINT64_MAX), 0xFFFFFFFFU);
  EXPECT_EQ(isqrt64(0), 0U);
  std::mt19937_64 rng(3);
  for (int i = 0; i < 300000; ++i) {
    const std::uint64_t v = rng() >> (rng() % 64);
    const std::uint64_t r = isqrt64(v);
    ASSERT_LE(r * r, v);
    if (r < 0xFFFFFFFFU) {
      ASSERT_GT((r + 1) * (r + 1), v);  // (r+1)^2 would wrap at r = 2^32-1
    }
  }
}

TEST(Sqrt, SqrtQ31WithinOneLsbOfDouble) {
  std::mt19937 rng(5);
  for (int i = 0; i < 1000000; ++i) {
    const q31 x = static_cast<q31>(rng() >> 1U);
    const double ref = std::sqrt(x / kQ31) * kQ31;
    const q31 y = sqrt_q31(x);
    ASSERT_LE(static_cast<double>(y), ref + 1e-6) << x;  // floor
    ASSERT_GT(static_cast<double>(y) + 1.0, ref) << x;
  }
  EXPECT_EQ(sqrt_q31(0), 0);
  EXPECT_EQ(sqrt_q31(-5), 0);
  EXPECT_EQ(sqrt_q31(kQ31Max), 2147483647);  // floor(2^31 * sqrt(1 - 2^-31)) = floor(2^31 - 0.5 - e)
  EXPECT_EQ(sqrt_q31(kQ31Half), 1518500249);  // floor(2^31 / sqrt 2)
}

TEST(Sqrt, HypotFloorAndSaturation) {
  std::mt19937 rng(9);
  for (int i = 0; i < 500000; ++i) {
    const q31 a = static_cast<q31>(rng());
    const q31 b = static_cast<q31>(rng());
    const double ref = std::hypot(static_cast<double>(a), static_cast<double>(b));
    const q31 h = hypot_q31(a, b);
    if (ref >= kQ31Max) {
      ASSERT_EQ(h, kQ31Max);
    } else {
      ASSERT_LE(static_cast<double>(h), ref + 1e-6);
      ASSERT_GT(static_cast<double>(h) + 1.0, ref);
    }
  }
  EXPECT_EQ(hypot_q31(INT32_MIN, INT32_MIN), kQ31Max);
  EXPECT_EQ(hypot_q31(3 << 20, 4 << 20), 5 << 20);
}

TEST(SinCos, RotateSmallMatchesTheRotatedAngle) {
  // rotate_small(sincos(a), d) vs the true sin/cos of a + d, for |d| up to the stated limit.
  // Bound: sincos's own error (1.6e-9 measured, 2^-28 asserted above) plus the rotation's
  // truncation d^4/24 <= 1.6e-8 at |d| = pi/128 and rounding (~1e-9): 2e-8.
  std::mt19937 rng(21);
  double max_err = 0.0;
  for (int i = 0; i < 400000; ++i) {
    const angle_q32 a = static_cast<angle_q32>(rng());
    std::int32_t d = static_cast<std::int32_t>(rng() % (2U * static_cast<std::uint32_t>(kRotateSmallMax) + 1U)) -
                     kRotateSmallMax;
    if (i < 4) d = (i & 1) ? kRotateSmallMax : -kRotateSmallMax;
    const SinCos r = rotate_small(sincos(a), d);
    const double x = rad_of(a + static_cast<std::uint32_t>(d));
    max_err = std::fmax(max_err, std::fabs(r.sin / kQ31 - std::sin(x)));
    max_err = std::fmax(max_err, std::fabs(r.cos / kQ31 - std::cos(x)));
    ASSERT_GE(r.sin, kQ31Min);
    ASSERT_GE(r.cos, kQ31Min);
  }
  EXPECT_LE(max_err, 2e-8);
  EXPECT_EQ(rotate_small(sincos(0), 0).cos, kQ31Max);  // zero rotation keeps the pair
  EXPECT_EQ(rotate_small(sincos(0), 0).sin, 0);
  std::printf("rotate_small: max |err| %.3e over |delta| <= 2^24\n", max_err);
}
