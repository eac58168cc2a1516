// Dead-time compensation (firmware/foc/deadtime.h).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "fixed/angle.h"
#include "foc/deadtime.h"

namespace {

using namespace hinf;

constexpr double kIBase_A = 4.0;  // a round base for the test; the function is base-agnostic
constexpr double kBusVPerCount = 3.3 / 4095 / 0.052, kL_H = 3.59e-3, kFTimer = 170e6;
constexpr std::uint16_t kArr = 4250U, kTd = 85U;
// Td 85 ticks, band 20 mA, the board's ARR, bus scale and clock, L = 3.59 mH
constexpr foc::DeadtimeComp kComp = foc::make_deadtime_comp(kTd, 0.02 / kIBase_A, kArr, kBusVPerCount, kL_H, kIBase_A, kFTimer);
static_assert(kComp.ok, "coefficients");
static_assert(!foc::make_deadtime_comp(kTd, 0.0, kArr, kBusVPerCount, kL_H, kIBase_A, kFTimer).ok &&
                  !foc::make_deadtime_comp(kTd, 2.0, kArr, kBusVPerCount, kL_H, kIBase_A, kFTimer).ok,
              "bad band refused");
static_assert(!foc::make_deadtime_comp(0U, 0.005, kArr, kBusVPerCount, kL_H, kIBase_A, kFTimer).ok,
              "no dead time: nothing to compensate (the app turns it off instead)");
static_assert(!foc::make_deadtime_comp(kTd, 0.005, 9000U, kBusVPerCount, kL_H, kIBase_A, kFTimer).ok &&
                  !foc::make_deadtime_comp(kTd, 0.005, kArr, kBusVPerCount, 0.0, kIBase_A, kFTimer).ok,
              "ARR beyond 2^13 (Y would overflow) or no inductance refused");
constexpr std::uint16_t kBus48 = 3097U;  // 48 V in bus counts

fx::q31 amps(double a) { return static_cast<fx::q31>(std::lround(a / kIBase_A * 2147483648.0)); }

// the frame at angle 0 (sin 0, cos 1 - 2^-31): d is phase a's axis
constexpr fx::SinCos kAxis0{0, fx::kQ31Max};

// The documented model in double: phase k's ripple at its high switch's turn-off (A).
double ripple_A(const double c[3], int k, double vbus) {
  double m = 0;
  for (int j = 0; j < 3; ++j) {
    if (j != k) m += std::fmin(c[j], c[k]);
  }
  const double y = kArr * (2 * c[k] - m) - c[k] * (3 * c[k] - (c[0] + c[1] + c[2]));
  return vbus / kFTimer / (3.0 * kArr * kL_H) * y;
}
// The documented correction in double (ticks, unrounded): Td/4 (sat(i_lo / w) + sat(i_hi / w)).
double correction(double i, double rho, double w) {
  const auto sat = [](double x) { return std::fmax(-1.0, std::fmin(1.0, x)); };
  return kTd / 4.0 * (sat((i - rho) / w) + sat((i + rho) / w));
}

TEST(Deadtime, ZeroCurrentAndEqualLegsNoCorrection) {
  // equal compare values: no phase voltage, no ripple; zero current: nothing
  const foc::Compare3 o = foc::deadtime_compensate({2125U, 2125U, 2125U}, foc::DQ{0, 0}, kAxis0, kComp, kArr, kBus48);
  EXPECT_EQ(o.a, 2125U);
  EXPECT_EQ(o.b, 2125U);
  EXPECT_EQ(o.c, 2125U);
}

TEST(Deadtime, FullCorrectionIsHalfTheDeadTimeRoundedHalfUp) {
  // a leg with current into the motor gets more high-side time, out of the motor less: i_d = 1 A
  // at angle 0 is i_a = 1 A, i_b = i_c = -0.5 A; +-42.5 ticks rounded half up: +43, -42 (the same
  // half tick on every leg: common mode)
  const foc::Compare3 o = foc::deadtime_compensate({2000U, 2000U, 2000U}, foc::DQ{amps(1.0), 0}, kAxis0, kComp, kArr, kBus48);
  EXPECT_EQ(o.a, 2043U);
  EXPECT_EQ(o.b, 1958U);
  EXPECT_EQ(o.c, 1958U);
}

TEST(Deadtime, EdgeRampIsLinearInsideTheBandAndMonotonic) {
  // no ripple (equal legs): both edges see the phase current; correction = 42.5 sat(i / 20 mA)
  std::int32_t prev = -1000;
  for (double i_mA = -30.0; i_mA <= 30.0; i_mA += 0.25) {
    const foc::Compare3 o = foc::deadtime_compensate({2000U, 2000U, 2000U}, foc::DQ{amps(i_mA * 1e-3), 0}, kAxis0, kComp, kArr, kBus48);
    const std::int32_t got = std::int32_t{o.a} - 2000;
    EXPECT_NEAR(got, correction(i_mA * 1e-3, 0.0, 0.02), 0.5 + 1e-3) << i_mA;
    EXPECT_GE(got, prev) << i_mA;
    prev = got;
  }
}

TEST(Deadtime, RippleMatchesTheModel) {
  // Q2.30 ripple against the double model: within 2^-20 relative plus 4 LSB (the truncations)
  const std::uint16_t cs[][3] = {{1000U, 2125U, 3000U}, {2600U, 1900U, 1850U}, {10U, 4240U, 2125U}, {3500U, 3400U, 700U}};
  for (const auto& c : cs) {
    const double cd[3] = {double(c[0]), double(c[1]), double(c[2])};
    const std::int32_t sum = c[0] + c[1] + c[2];
    for (int k = 0; k < 3; ++k) {
      const int o1 = (k + 1) % 3, o2 = (k + 2) % 3;
      const std::int32_t got = foc::deadtime_ripple(c[k], c[o1], c[o2], sum, kArr, kBus48, kComp);
      const double want = ripple_A(cd, k, kBus48 * kBusVPerCount) / kIBase_A * 1073741824.0;
      EXPECT_NEAR(got, want, std::fabs(want) * 1e-6 + 4.0) << c[0] << " " << c[1] << " " << c[2] << " leg " << k;
    }
  }
  // a leg alone high (a: 3000, b, c: 1000): phase a's current rises while it is high alone
  const double cd[3] = {3000, 1000, 1000};
  EXPECT_GT(ripple_A(cd, 0, 48.0), 0.005);
}

// The phases from the dq current at any frame angle, with unequal legs: each leg's correction
// equals the documented model (in double, with the ripple from the compare values) within 1 tick
// (the Q2.30 truncations and the rounding), near and far from the band.
TEST(Deadtime, PhasesOfTheDqCurrentAtAnyAngle) {
  const std::uint16_t c[3] = {2300U, 1900U, 2175U};
  const double cd[3] = {2300.0, 1900.0, 2175.0};
  for (double th = 0.0; th < 6.2832; th += 0.01) {
    const fx::SinCos sc = fx::sincos(static_cast<fx::angle_q32>(th / 6.283185307179586 * 4294967296.0));
    for (const double mag : {0.004, 0.015, 0.3, 1.5}) {
      const double id = mag * 0.8, iq = mag * 0.6;
      const foc::Compare3 o = foc::deadtime_compensate({c[0], c[1], c[2]}, foc::DQ{amps(id), amps(iq)}, sc, kComp, kArr, kBus48);
      const double al = id * std::cos(th) - iq * std::sin(th), be = id * std::sin(th) + iq * std::cos(th);
      const double ph[3] = {al, -al / 2 + std::sqrt(3.0) / 2 * be, -al / 2 - std::sqrt(3.0) / 2 * be};
      const int got[3] = {o.a - c[0], o.b - c[1], o.c - c[2]};
      for (int x = 0; x < 3; ++x) {
        const double want = correction(ph[x], ripple_A(cd, x, kBus48 * kBusVPerCount), 0.02);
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
  const foc::Compare3 o = foc::deadtime_compensate({10U, 4240U, 4249U}, foc::DQ{amps(-1.0), 0}, kAxis0, kComp, kArr, kBus48);
  EXPECT_EQ(o.a, 0U);
  EXPECT_EQ(o.b, 4250U);
  EXPECT_EQ(o.c, 4250U);
}

}  // namespace
