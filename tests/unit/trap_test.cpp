// Trapping overflow debug mode (preset host-trap: -fsanitize=signed-integer-overflow,shift with
// traps, HINF_FX_CHECK=1 in firmware/fixed/q.h). Built only in that mode (tests/unit/CMakeLists.txt).
//  * The saturating paths at their extremes never wrap (they must run without trapping).
//  * A deliberately wrapping operation is caught: death tests (the child process traps).
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>

#include "fixed/q.h"

namespace {

using namespace hinf::fx;
static_assert(detail::kFxCheck, "this test is built with HINF_FX_CHECK=1 (preset host-trap)");

// Values through volatile so the operations happen at run time.
template <typename T>
T rt(T v) {
  volatile T x = v;
  return x;
}

TEST(TrapMode, SaturatingPathsAtTheirExtremesDoNotTrap) {
  EXPECT_EQ(mul_q31(rt<q31>(INT32_MIN), rt<q31>(INT32_MIN)), kQ31Max);  // -1 x -1 saturates
  EXPECT_EQ(add_sat(rt(kQ31Max), rt(kQ31Max)), kQ31Max);
  EXPECT_EQ(sub_sat(rt(kQ31Min), rt(kQ31Max)), kQ31Min);
  EXPECT_EQ(neg_sat(rt<q31>(INT32_MIN)), kQ31Max);
  EXPECT_EQ(shl_sat(rt(kQ31Max), rt(31U)), kQ31Max);
  EXPECT_EQ(mul_shift(rt<std::int32_t>(INT32_MIN), rt<std::int32_t>(INT32_MIN), rt(1U)), kQ31Max);
  // rounding add at the top of the documented range: v + 2^(n-1) <= INT64_MAX
  EXPECT_EQ(rshift_round(rt<std::int64_t>(INT64_MAX - (std::int64_t{1} << 30)), rt(31U)), INT64_MAX >> 31);
  // two full-scale products of the symmetric range accumulate exactly (q.h: "up to two
  // full-scale terms"): 2 (2^31 - 1)^2 < 2^63
  const std::int64_t two = mac(mac(0, rt(kQ31Min), rt(kQ31Min)), rt(kQ31Min), rt(kQ31Min));
  EXPECT_EQ(two, 2 * (std::int64_t{kQ31Min} * kQ31Min));
}

TEST(TrapModeDeathTest, ThirdFullScaleProductWrapsTheAccumulatorAndTraps) {
  // 3 (2^31 - 1)^2 > 2^63 - 1: the int64 accumulation would wrap.
  EXPECT_DEATH(
      {
        std::int64_t acc = 0;
        for (int k = 0; k < 3; ++k) acc = mac(acc, rt(kQ31Min), rt(kQ31Min));
        std::printf("%lld\n", static_cast<long long>(acc));
      },
      "");
}

TEST(TrapModeDeathTest, RoundingAddThatWouldWrapTraps) {
  EXPECT_DEATH(std::printf("%lld\n", static_cast<long long>(rshift_round(rt<std::int64_t>(INT64_MAX), rt(1U)))), "");
}

TEST(TrapModeDeathTest, ShiftCountOutsideItsRangeTraps) {
  EXPECT_DEATH(std::printf("%d\n", shr_round(rt<q31>(12345), rt(0U))), "");
}

// A case only HINF_FX_CHECK catches (no undefined behaviour: an int64 shift by 63 is defined):
// mul_shift documents shift 1..62.
TEST(TrapModeDeathTest, MulShiftBeyondItsDocumentedRangeTrapsByTheFxCheck) {
  EXPECT_DEATH(std::printf("%d\n", mul_shift(rt<std::int32_t>(3), rt<std::int32_t>(5), rt(63U))), "");
}

TEST(TrapModeDeathTest, PlainSignedOverflowTraps) {
  EXPECT_DEATH(std::printf("%d\n", rt<std::int32_t>(INT32_MAX) + rt<std::int32_t>(1)), "");
}

}  // namespace
