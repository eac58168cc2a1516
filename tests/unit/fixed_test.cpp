// Q1.31 / Q1.15 arithmetic against exact integer / double-precision references.
// Exhaustive over all 2^16 Q15 inputs where the routine is unary or one operand is swept
// exhaustively against a dense set of the other; dense and random sweeps for Q31.
#include "fixed/q.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <utility>
#include <vector>

using namespace hinf::fx;

namespace {
// Reference round-to-nearest, ties toward +inf, of num / 2^n using exact long double/int math.
std::int64_t ref_round_shift(__int128 v, unsigned n) {
  const __int128 half = static_cast<__int128>(1) << (n - 1);
  __int128 r = v + half;
  // floor division by 2^n
  __int128 q = r >> n;
  return static_cast<std::int64_t>(q);
}
std::int64_t clamp_sym(std::int64_t v, std::int64_t max) { return v > max ? max : (v < -max ? -max : v); }

// Q31 sample set: edges, powers of two and their neighbours, and random values.
std::vector<q31> q31_samples() {
  std::vector<q31> s = {0, 1, -1, 2, -2, kQ31Max, kQ31Min, INT32_MIN, kQ31Max - 1, kQ31Min + 1, kQ31Half, -kQ31Half};
  for (int b = 0; b < 31; ++b) {
    const q31 p = static_cast<q31>(1U << b);
    for (q31 v : {p, p - 1, p + 1}) {
      s.push_back(v);
      s.push_back(-v);
    }
  }
  std::mt19937 rng(1234);
  for (int i = 0; i < 3000; ++i) s.push_back(static_cast<q31>(rng()));
  return s;
}
}  // namespace

TEST(Q15, AddSubNegExhaustiveFirstOperand) {
  const std::vector<std::int32_t> others = {-32768, -32767, -32766, -16384, -1, 0, 1, 16384, 32766, 32767};
  for (std::int32_t a = -32768; a <= 32767; ++a) {
    const q15 qa = static_cast<q15>(a);
    ASSERT_EQ(neg_sat(qa), clamp_sym(-a, 32767));
    for (std::int32_t b : others) {
      const q15 qb = static_cast<q15>(b);
      ASSERT_EQ(add_sat(qa, qb), clamp_sym(a + b, 32767)) << a << "+" << b;
      ASSERT_EQ(sub_sat(qa, qb), clamp_sym(a - b, 32767)) << a << "-" << b;
    }
  }
}

TEST(Q15, MulExhaustiveAgainstDense) {
  // All 2^16 values of a against every 97th value of b plus the edges: 44M products.
  std::vector<std::int32_t> bs = {-32768, -32767, -1, 0, 1, 32767};
  for (std::int32_t b = -32768; b <= 32767; b += 97) bs.push_back(b);
  for (std::int32_t a = -32768; a <= 32767; ++a) {
    for (std::int32_t b : bs) {
      const std::int64_t ref = clamp_sym(ref_round_shift(static_cast<__int128>(a) * b, 15), 32767);
      ASSERT_EQ(mul_q15(static_cast<q15>(a), static_cast<q15>(b)), ref) << a << "*" << b;
    }
  }
  EXPECT_EQ(mul_q15(INT16_MIN, INT16_MIN), kQ15Max);  // -1 x -1 saturates
  EXPECT_EQ(mul_q15(kQ15Max, kQ15Max), 32766);        // (1-2^-15)^2 rounds to 1 - 2^-14
}

TEST(Q15, ConversionsToAndFromQ31) {
  for (std::int32_t a = -32768; a <= 32767; ++a) {
    const q31 w = q15_to_q31(static_cast<q15>(a));
    ASSERT_EQ(w, a * 65536);
    ASSERT_EQ(q31_to_q15(w), clamp_sym(a, 32767));  // exact round trip except -1.0
    // Rounding at the half-LSB points: +0.5 LSB rounds up, just below rounds down.
    if (a < 32767 && a > -32768) {
      ASSERT_EQ(q31_to_q15(w + 32768), clamp_sym(a + 1, 32767));
      ASSERT_EQ(q31_to_q15(w + 32767), a);
    }
  }
  EXPECT_EQ(q31_to_q15(kQ31Max), kQ15Max);  // saturates rather than wrapping to -1.0
}

TEST(Q31, AddSubNegAbsSaturate) {
  const auto s = q31_samples();
  for (q31 a : s) {
    ASSERT_EQ(neg_sat(a), clamp_sym(-static_cast<std::int64_t>(a), kQ31Max));
    ASSERT_EQ(abs_sat(a), clamp_sym(std::llabs(a), kQ31Max));
    for (std::size_t j = 0; j < s.size(); j += 7) {
      const q31 b = s[j];
      ASSERT_EQ(add_sat(a, b), clamp_sym(std::int64_t{a} + b, kQ31Max));
      ASSERT_EQ(sub_sat(a, b), clamp_sym(std::int64_t{a} - b, kQ31Max));
    }
  }
  EXPECT_EQ(add_sat(kQ31Max, 1), kQ31Max);
  EXPECT_EQ(sub_sat(kQ31Min, 1), kQ31Min);
  EXPECT_EQ(neg_sat(INT32_MIN), kQ31Max);
  EXPECT_EQ(sat_q31(INT32_MIN), kQ31Min);  // -1.0 itself is outside the symmetric range
}

TEST(Q31, MulRoundsToNearestAndSaturates) {
  const auto s = q31_samples();
  for (q31 a : s) {
    for (q31 b : s) {
      const std::int64_t ref = clamp_sym(ref_round_shift(static_cast<__int128>(a) * b, 31), kQ31Max);
      ASSERT_EQ(mul_q31(a, b), ref) << a << "*" << b;
    }
  }
  EXPECT_EQ(mul_q31(INT32_MIN, INT32_MIN), kQ31Max);
  EXPECT_EQ(mul_q31(kQ31Half, kQ31Half), kQ31Half / 2);
  EXPECT_EQ(mul_q31(1, kQ31Half), 1);   // 0.5 LSB ties up
  EXPECT_EQ(mul_q31(-1, kQ31Half), 0);  // -0.5 LSB ties up (toward +inf)
  EXPECT_EQ(mul_q31(-1, kQ31Half + 1), -1);
}

TEST(Q31, MulQ31Q15AndMulShift) {
  const auto s = q31_samples();
  std::mt19937 rng(77);
  for (q31 a : s) {
    for (std::int32_t b = -32768; b <= 32767; b += 211) {
      const std::int64_t ref = clamp_sym(ref_round_shift(static_cast<__int128>(a) * b, 15), kQ31Max);
      ASSERT_EQ(mul_q31_q15(a, static_cast<q15>(b)), ref);
    }
    for (int k = 0; k < 20; ++k) {
      const std::int32_t m = static_cast<std::int32_t>(rng());
      const unsigned sh = 1U + rng() % 62U;
      const std::int64_t ref = clamp_sym(ref_round_shift(static_cast<__int128>(a) * m, sh), kQ31Max);
      ASSERT_EQ(mul_shift(a, m, sh), ref) << a << "*" << m << ">>" << sh;
    }
  }
}

TEST(Q31, MacIsExactAndAccToQ31Rounds) {
  std::mt19937 rng(99);
  for (int i = 0; i < 200000; ++i) {
    const q31 a = static_cast<q31>(rng()), b = static_cast<q31>(rng());
    const q31 c = static_cast<q31>(rng()), d = static_cast<q31>(rng());
    const std::int64_t acc = mac(mac(0, a, b), c, d);  // two full-scale terms: exact (< 2^63)
    const __int128 ref = static_cast<__int128>(a) * b + static_cast<__int128>(c) * d;
    ASSERT_EQ(static_cast<__int128>(acc), ref);
    ASSERT_EQ(acc_to_q31(acc, 31), clamp_sym(ref_round_shift(ref, 31), kQ31Max));
  }
}

// acc_to_q31 with a compile-time shift compares the rounded accumulator with the scaled bounds
// (its Cortex-M4 fast form); a run-time shift forms the quotient. Both must equal the reference
// at and around every saturation boundary and the rounding ties, for every shift 1..62.
template <unsigned S>
void check_acc_to_q31_at_shift(std::mt19937_64& rng) {
  const __int128 scale = static_cast<__int128>(1) << S, half = scale / 2;
  const __int128 hi = static_cast<__int128>(2147483648LL) * scale - half;  // rounds to 2^31
  const __int128 lo = static_cast<__int128>(-2147483647LL) * scale - half;  // rounds to -(2^31 - 1)
  const __int128 lim = static_cast<__int128>(INT64_MAX) - half;            // the rounding add fits
  std::vector<__int128> v = {0, 1, -1, half, -half, half - 1, -half - 1, lim, -lim, INT64_MIN + 0, INT64_MIN + 1};
  for (const __int128 b : {hi, lo, hi - scale, lo + scale, static_cast<__int128>(0)})
    for (int d = -3; d <= 3; ++d) v.push_back(b + d);
  for (int i = 0; i < 2000; ++i) {
    v.push_back(static_cast<std::int64_t>(rng()));
    v.push_back(static_cast<std::int64_t>(rng()) >> (rng() % 63U));
  }
  volatile unsigned s_rt = S;  // run-time shift: the quotient form
  for (const __int128 x : v) {
    if (x > lim || x < INT64_MIN) continue;  // outside the caller's bound (rshift_round would overflow)
    const auto acc = static_cast<std::int64_t>(x);
    const std::int64_t ref = clamp_sym(ref_round_shift(x, S), kQ31Max);
    ASSERT_EQ(acc_to_q31(acc, S), ref) << "shift " << S << " acc " << acc;
    ASSERT_EQ(acc_to_q31(acc, s_rt), ref) << "run-time shift " << S << " acc " << acc;
    ASSERT_EQ(mul_shift(static_cast<std::int32_t>(acc >> 32), 1, S), clamp_sym(ref_round_shift(acc >> 32, S), kQ31Max));
  }
}
template <unsigned... S>
void check_acc_to_q31_all(std::integer_sequence<unsigned, S...>, std::mt19937_64& rng) {
  (check_acc_to_q31_at_shift<S + 1U>(rng), ...);
}

TEST(Q31, AccToQ31EveryShiftAtTheBounds) {
  std::mt19937_64 rng(2026);
  check_acc_to_q31_all(std::make_integer_sequence<unsigned, 62>{}, rng);
}

TEST(Q31, ShiftsRoundAndSaturate) {
  const auto s = q31_samples();
  for (q31 a : s) {
    for (unsigned n = 1; n < 31; ++n) {
      ASSERT_EQ(shr_round(a, n), ref_round_shift(a, n));
      ASSERT_EQ(shl_sat(a, n), clamp_sym(static_cast<std::int64_t>(a) * (std::int64_t{1} << n), kQ31Max));
    }
    ASSERT_EQ(shl_sat(a, 0), sat_q31(a));  // INT32_MIN (-1.0) saturates to the symmetric range
  }
  EXPECT_EQ(shr_round(3, 1), 2);    // 1.5 -> 2
  EXPECT_EQ(shr_round(-3, 1), -1);  // -1.5 -> -1 (ties up)
  EXPECT_EQ(shl_sat(1 << 30, 1), kQ31Max);
  EXPECT_EQ(shl_sat(-(1 << 30), 2), kQ31Min);
}

TEST(Q31, CompileTimeConversions) {
  static_assert(q31_from_double(0.5) == kQ31Half);
  static_assert(q31_from_double(1.0) == kQ31Max);
  static_assert(q31_from_double(-1.0) == kQ31Min);
  static_assert(q31_from_double(-2.0) == kQ31Min);
  static_assert(q15_from_double(0.25) == 8192);
  static_assert(q15_from_double(-1.0) == kQ15Min);
  static_assert(from_double(1.5, 20) == 1572864);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 100000; ++i) {
    const double x = u(rng);
    ASSERT_LE(std::fabs(q31_from_double(x) - x * 2147483648.0), 0.5 + 1e-6);
  }
}
