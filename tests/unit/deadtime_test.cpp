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
static_assert(!foc::make_deadtime_comp(0U, 0.005).ok, "no dead time: nothing to compensate (the app turns it off instead)");
static_assert(foc::make_deadtime_comp(136U, 0.0125 / 4.0).half_ticks == 68, "even dead time: the full half");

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
