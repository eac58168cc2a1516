// Dead-time compensation (firmware/foc/deadtime.h).
#include <gtest/gtest.h>

#include <cmath>

#include "foc/deadtime.h"

namespace {

using namespace hinf;

constexpr double kIBase_A = 4.0;  // a round base for the test; the function is base-agnostic
constexpr foc::DeadtimeComp kComp = foc::make_deadtime_comp(85U, 0.02 / kIBase_A);  // Td 85 ticks, band 20 mA
static_assert(kComp.ok, "coefficients");
static_assert(!foc::make_deadtime_comp(85U, 0.0).ok && !foc::make_deadtime_comp(85U, 2.0).ok, "bad band refused");

fx::q31 amps(double a) { return static_cast<fx::q31>(std::lround(a / kIBase_A * 2147483648.0)); }

TEST(Deadtime, ZeroCurrentNoCorrection) {
  const foc::Compare3 c{1000U, 2125U, 3000U};
  const foc::Compare3 o = foc::deadtime_compensate(c, 0, 0, 0, kComp, 4250U);
  EXPECT_EQ(o.a, 1000U);
  EXPECT_EQ(o.b, 2125U);
  EXPECT_EQ(o.c, 3000U);
}

TEST(Deadtime, FullCorrectionOutsideTheBandIsHalfTheDeadTime) {
  // ramp saturates at 1 - 2^-31: round(85 / 2 - tiny) = 42 (documented |error| <= 0.5 tick)
  EXPECT_EQ(foc::deadtime_ticks(amps(0.5), kComp), 42);
  EXPECT_EQ(foc::deadtime_ticks(amps(-0.5), kComp), -42);
  EXPECT_EQ(foc::deadtime_ticks(amps(1.9), kComp), 42);
  // a leg with current into the motor gets more high-side time, out of the motor less
  const foc::Compare3 o = foc::deadtime_compensate({2000U, 2000U, 2000U}, amps(1.0), amps(-0.6), amps(-0.4), kComp, 4250U);
  EXPECT_EQ(o.a, 2042U);
  EXPECT_EQ(o.b, 1958U);
  EXPECT_EQ(o.c, 1958U);
}

TEST(Deadtime, LinearInsideTheBandAndMonotonic) {
  // |i| < 20 mA: ramp = i / 20 mA, correction = ramp * 42.5 ticks rounded
  for (double i_mA = -30.0; i_mA <= 30.0; i_mA += 0.5) {
    const double ramp = std::fmax(-1.0, std::fmin(1.0, i_mA / 20.0));
    EXPECT_NEAR(foc::deadtime_ticks(amps(i_mA * 1e-3), kComp), ramp * 42.5, 0.5 + 1e-6) << i_mA;
  }
  std::int32_t prev = -1000;
  for (double i_mA = -30.0; i_mA <= 30.0; i_mA += 0.1) {
    const std::int32_t d = foc::deadtime_ticks(amps(i_mA * 1e-3), kComp);
    EXPECT_GE(d, prev) << i_mA;
    prev = d;
  }
  EXPECT_EQ(foc::deadtime_ticks(amps(0.010), kComp), 21);  // half the band: round(21.25)
}

TEST(Deadtime, ClampsToThePeriod) {
  const foc::Compare3 o = foc::deadtime_compensate({10U, 4240U, 0U}, amps(-1.0), amps(1.0), amps(-1.0), kComp, 4250U);
  EXPECT_EQ(o.a, 0U);
  EXPECT_EQ(o.b, 4250U);
  EXPECT_EQ(o.c, 0U);
}

}  // namespace

namespace {
// The ramp's definition, saturated product then the Td product (deadtime_ticks decides the
// saturation by compile-time current thresholds instead): must agree for every current.
std::int32_t ticks_by_definition(fx::q31 i, const foc::DeadtimeComp& k) {
  const fx::q31 ramp = fx::mul_shift(i, k.ramp_m, k.ramp_shift);
  return static_cast<std::int32_t>(fx::rshift_round(std::int64_t{ramp} * k.td_ticks, 32U));
}
}  // namespace

TEST(Deadtime, SaturationThresholdsAreExact) {
  for (const double band_A : {0.02, 0.001, 0.5, 3.9}) {
    for (const std::uint16_t td : {std::uint16_t{1}, std::uint16_t{85}, std::uint16_t{1000}}) {
      const foc::DeadtimeComp k = foc::make_deadtime_comp(td, band_A / kIBase_A);
      ASSERT_TRUE(k.ok) << band_A;
      // the ramp saturates exactly from the thresholds on, and not one LSB before
      EXPECT_EQ(fx::mul_shift(k.i_sat_hi, k.ramp_m, k.ramp_shift), fx::kQ31Max) << band_A;
      EXPECT_LT(fx::mul_shift(k.i_sat_hi - 1, k.ramp_m, k.ramp_shift), fx::kQ31Max) << band_A;
      EXPECT_EQ(fx::mul_shift(k.i_sat_lo, k.ramp_m, k.ramp_shift), fx::kQ31Min) << band_A;
      EXPECT_GT(fx::mul_shift(k.i_sat_lo + 1, k.ramp_m, k.ramp_shift), fx::kQ31Min) << band_A;
      for (const std::int64_t c : {std::int64_t{k.i_sat_hi}, std::int64_t{k.i_sat_lo}, std::int64_t{0},
                                   std::int64_t{INT32_MAX}, std::int64_t{INT32_MIN}}) {
        for (std::int64_t d = -3; d <= 3; ++d) {
          const std::int64_t i = c + d;
          if (i < INT32_MIN || i > INT32_MAX) continue;
          EXPECT_EQ(foc::deadtime_ticks(static_cast<fx::q31>(i), k), ticks_by_definition(static_cast<fx::q31>(i), k))
              << band_A << " " << i;
        }
      }
      std::uint64_t x = 0x9E3779B97F4A7C15ULL;  // xorshift: currents over the whole range
      for (int n = 0; n < 20000; ++n) {
        x ^= x << 13U;
        x ^= x >> 7U;
        x ^= x << 17U;
        const auto i = static_cast<fx::q31>(static_cast<std::uint32_t>(x) >> (1U + (x >> 59U) % 31U));  // every magnitude
        const fx::q31 s = (x & 1U) != 0U ? -i : i;
        ASSERT_EQ(foc::deadtime_ticks(s, k), ticks_by_definition(s, k)) << band_A << " " << s;
      }
    }
  }
}
