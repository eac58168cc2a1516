// Dead-time compensation (firmware/foc/deadtime.h).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "fixed/angle.h"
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

// the frame at angle 0 (sin 0, cos 1 - 2^-31): d is phase a's axis
constexpr fx::SinCos kAxis0{0, fx::kQ31Max};

TEST(Deadtime, ZeroCurrentNoCorrection) {
  const foc::Compare3 c{1000U, 2125U, 3000U};
  const foc::Compare3 o = foc::deadtime_compensate(c, foc::DQ{0, 0}, kAxis0, kComp, 4250U);
  EXPECT_EQ(o.a, 1000U);
  EXPECT_EQ(o.b, 2125U);
  EXPECT_EQ(o.c, 3000U);
}

TEST(Deadtime, FullCorrectionOutsideTheBandIsHalfTheDeadTime) {
  // clamp at the integer half of 85 ticks: 42 (documented |error| <= 0.5 tick)
  EXPECT_EQ(foc::deadtime_ticks(amps(0.5), kComp), 42);
  EXPECT_EQ(foc::deadtime_ticks(amps(-0.5), kComp), -42);
  EXPECT_EQ(foc::deadtime_ticks(amps(1.9), kComp), 42);
  // a leg with current into the motor gets more high-side time, out of the motor less:
  // i_d = 1 A at angle 0 is i_a = 1 A, i_b = i_c = -0.5 A
  const foc::Compare3 o = foc::deadtime_compensate({2000U, 2000U, 2000U}, foc::DQ{amps(1.0), 0}, kAxis0, kComp, 4250U);
  EXPECT_EQ(o.a, 2042U);
  EXPECT_EQ(o.b, 1958U);
  EXPECT_EQ(o.c, 1958U);
}

TEST(Deadtime, LinearInsideTheBandAndMonotonic) {
  // |i| < 20 mA: ramp = i / 20 mA, correction = ramp * 42.5 ticks rounded, clamped to 42
  for (double i_mA = -30.0; i_mA <= 30.0; i_mA += 0.5) {
    const double ramp = std::fmax(-1.0, std::fmin(1.0, i_mA / 20.0));
    const double want = std::fmax(-42.0, std::fmin(42.0, ramp * 42.5));
    EXPECT_NEAR(foc::deadtime_ticks(amps(i_mA * 1e-3), kComp), want, 0.5 + 1e-6) << i_mA;
  }
  std::int32_t prev = -1000;
  for (double i_mA = -30.0; i_mA <= 30.0; i_mA += 0.1) {
    const std::int32_t d = foc::deadtime_ticks(amps(i_mA * 1e-3), kComp);
    EXPECT_GE(d, prev) << i_mA;
    prev = d;
  }
  EXPECT_EQ(foc::deadtime_ticks(amps(0.010), kComp), 21);  // half the band: round(21.25)
}

// The phases from the dq current at any frame angle: each leg's correction equals the per-leg
// correction of that phase's current (computed here in double) within 1 tick (the Q2.30
// truncation and the per-leg rounding), for currents near and far from the band.
TEST(Deadtime, PhasesOfTheDqCurrentAtAnyAngle) {
  for (double th = 0.0; th < 6.2832; th += 0.01) {
    const fx::SinCos sc = fx::sincos(static_cast<fx::angle_q32>(th / 6.283185307179586 * 4294967296.0));
    for (const double mag : {0.004, 0.015, 0.3, 1.5}) {
      const double id = mag * 0.8, iq = mag * 0.6;
      const foc::Compare3 o = foc::deadtime_compensate({2000U, 2000U, 2000U}, foc::DQ{amps(id), amps(iq)}, sc, kComp, 4250U);
      const double al = id * std::cos(th) - iq * std::sin(th), be = id * std::sin(th) + iq * std::cos(th);
      const double ph[3] = {al, -al / 2 + std::sqrt(3.0) / 2 * be, -al / 2 - std::sqrt(3.0) / 2 * be};
      const int got[3] = {o.a - 2000, o.b - 2000, o.c - 2000};
      for (int x = 0; x < 3; ++x) {
        const double want = std::fmax(-42.0, std::fmin(42.0, ph[x] / 0.020 * 42.5));
        ASSERT_LE(std::fabs(got[x] - want), 1.0) << th << " " << mag << " leg " << x;
      }
    }
  }
}

// Input dead-zone inverse: each leg gets clamp(x_k, +-dz), x_k its compare value minus the mean.
TEST(Deadzone, AddsTheDeadZoneInTheDirectionOfEachPhaseVoltage) {
  // mean 2000: x = +300, -290, -10 ticks; dz 22 ticks: +22, -22, -10 (inside the ramp: itself)
  const foc::Compare3 in{2300U, 1710U, 1990U};
  const foc::Compare3 o = foc::deadzone_compensate(in, in, 22, 4250U);
  EXPECT_EQ(o.a, 2322U);
  EXPECT_EQ(o.b, 1688U);
  EXPECT_EQ(o.c, 1980U);
  // the correction's sign comes from the first argument, it is added to the second
  const foc::Compare3 o2 = foc::deadzone_compensate(in, foc::Compare3{100U, 100U, 4240U}, 22, 4250U);
  EXPECT_EQ(o2.a, 122U);
  EXPECT_EQ(o2.b, 78U);
  EXPECT_EQ(o2.c, 4230U);
  // zero dead zone, equal legs: nothing; clamped to the period at both ends
  EXPECT_EQ(foc::deadzone_compensate(in, in, 0, 4250U).a, 2300U);
  const foc::Compare3 e = foc::deadzone_compensate(foc::Compare3{4250U, 0U, 2125U}, foc::Compare3{4240U, 5U, 2125U}, 22, 4250U);
  EXPECT_EQ(e.a, 4250U);
  EXPECT_EQ(e.b, 0U);
  EXPECT_EQ(e.c, 2125U);
}

TEST(Deadtime, ClampsToThePeriod) {
  // i_a = -1 A, i_b = +0.5 A, i_c = +0.5 A (i_d = -1 A at angle 0)
  const foc::Compare3 o = foc::deadtime_compensate({10U, 4240U, 4249U}, foc::DQ{amps(-1.0), 0}, kAxis0, kComp, 4250U);
  EXPECT_EQ(o.a, 0U);
  EXPECT_EQ(o.b, 4250U);
  EXPECT_EQ(o.c, 4250U);
}

}  // namespace
