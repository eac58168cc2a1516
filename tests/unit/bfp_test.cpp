// Block floating point (firmware/fixed/bfp.h) against double: each operation keeps 30 bits.
#include <gtest/gtest.h>

#include <cmath>

#include "fixed/bfp.h"

namespace hinf::fx {
namespace {

double val(Bfp a) { return std::ldexp(static_cast<double>(a.m), a.e); }
Bfp of(double v) {  // test-side conversion (the firmware builds constants with bfp_const)
  int e = 0;
  const double f = std::frexp(v, &e);  // v = f 2^e, 0.5 <= |f| < 1
  return bfp(static_cast<std::int64_t>(std::llround(std::ldexp(f, 40))), e - 40);
}
// 30 significant bits, a few roundings: relative 2^-27
constexpr double kRel = 7.5e-9;

TEST(Bfp, NormalisesAndRounds) {
  const Bfp a = bfp(3);
  EXPECT_GE(a.m, 1 << 29);
  EXPECT_LT(a.m, 1 << 30);
  EXPECT_EQ(val(a), 3.0);
  EXPECT_EQ(val(bfp(-5, -2)), -1.25);
  EXPECT_EQ(bfp(0).m, 0);
  EXPECT_EQ(val(bfp(INT64_MIN)), -9223372036854775808.0);
  EXPECT_EQ(val(bfp((std::int64_t{1} << 31) - 1)), 2147483648.0);  // rounds up, carries into the exponent
}

TEST(Bfp, ArithmeticMatchesDouble) {
  const double xs[] = {4.3, -3.59e-3, 24.5e-3, 1.1e-7, 12345.678, -0.5, 7.0};
  for (double x : xs) {
    for (double y : xs) {
      EXPECT_NEAR(val(bfp_mul(of(x), of(y))), x * y, std::fabs(x * y) * kRel);
      EXPECT_NEAR(val(bfp_div(of(x), of(y))), x / y, std::fabs(x / y) * kRel);
      EXPECT_NEAR(val(bfp_add(of(x), of(y))), x + y, (std::fabs(x) + std::fabs(y)) * kRel);
      EXPECT_EQ(bfp_lt(of(x), of(y)), x < y);
    }
    if (x > 0) {
      EXPECT_NEAR(val(bfp_sqrt(of(x))), std::sqrt(x), std::sqrt(x) * kRel);
      EXPECT_NEAR(val(bfp_ln(of(x))), std::log(x), 4e-9 * (1 + std::fabs(std::log(x))));
    }
  }
  EXPECT_EQ(bfp_div(of(1.0), Bfp{}).m, 0);
  EXPECT_EQ(bfp_sqrt(of(-1.0)).m, 0);
}

TEST(Bfp, FixedAndDecimal) {
  EXPECT_EQ(bfp_to_fixed(of(1.5), 4), 24);
  EXPECT_EQ(bfp_to_fixed(of(-1.5), 0), -2);  // ties away from zero
  std::int32_t d = 0;
  int e = 0;
  bfp_decimal(of(4.2988e-3), 5, d, e);
  EXPECT_EQ(d, 42988);
  EXPECT_EQ(e, -7);
  bfp_decimal(of(-73.5), 3, d, e);
  EXPECT_EQ(d, -735);
  EXPECT_EQ(e, -1);
  constexpr Bfp k = bfp_const(0.157e-3);
  EXPECT_NEAR(val(k), 0.157e-3, 0.157e-3 * 1e-9);
}

}  // namespace
}  // namespace hinf::fx
