// FOC transforms (firmware/foc/transforms.h) against double-precision references.
// Errors are measured in LSB of Q1.31 (or in timer ticks for SVPWM) and asserted against bounds
// derived from the implementation: 0.5 LSB for the single final rounding, plus the quantisation
// of each compile-time constant times the size of what it multiplies. Every test prints the
// measured maximum next to its bound.
#include "foc/transforms.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <algorithm>
#include <random>
#include <vector>

using namespace hinf::fx;
using namespace hinf::foc;

namespace {
using ld = long double;  // x86 80-bit: 64-bit mantissa, so products of two Q31 raws are exact
constexpr ld kS = 2147483648.0L;  // 2^31: raw units per 1.0
const ld kSqrt3 = std::sqrt(3.0L);
const ld kTwoPi = 6.283185307179586476925286766559L;

// Quantisation errors of the constants, in raw LSB of the constant (recomputed here from their
// definition, not read from the implementation): round(2^31/sqrt3) - 2^31/sqrt3 etc.
const ld kErrInvSqrt3 = std::fabs(std::round(kS / kSqrt3) - kS / kSqrt3);   // 0.253
const ld kErrSqrt3Half = std::fabs(std::round(kS * kSqrt3 / 2) - kS * kSqrt3 / 2);  // 0.38

ld L(std::int64_t v) { return static_cast<ld>(v); }
ld clamp_sym(ld x) { return x > kQ31Max ? L(kQ31Max) : (x < kQ31Min ? L(kQ31Min) : x); }

// Q31 sample set: extremes (INT32_MIN = -1.0 included), powers of two and neighbours, random.
std::vector<q31> q31_samples(unsigned n_random, unsigned seed) {
  std::vector<q31> s = {0, 1, -1, kQ31Max, kQ31Min, INT32_MIN, kQ31Max - 1, kQ31Half, -kQ31Half,
                        q31_from_double(1.0 / 1.7320508075688772), q31_from_double(2.0 / 3.0)};
  for (int b = 0; b < 31; b += 3) {
    const q31 p = static_cast<q31>(1U << b);
    for (q31 v : {p, p - 1, p + 1}) {
      s.push_back(v);
      s.push_back(-v);
    }
  }
  std::mt19937 rng(seed);
  for (unsigned i = 0; i < n_random; ++i) s.push_back(static_cast<q31>(rng()));
  return s;
}

// Angles: both sides of every sincos table entry (k*2^24) and every nearest-entry switch point
// (k*2^24 + 2^23), +-90 deg, +-180 deg, and random angles.
std::vector<angle_q32> angle_samples(unsigned n_random, unsigned seed) {
  std::vector<angle_q32> a = {0, kAngleQuarter, 3U * kAngleQuarter, kAngleHalf, kAngleHalf - 1U,
                              kAngleHalf + 1U, kAngleQuarter - 1U, kAngleQuarter + 1U};
  for (std::uint32_t k = 0; k < 256; ++k) {
    for (std::uint32_t base : {k << 24U, (k << 24U) + (1U << 23U)}) {
      a.push_back(base - 1U);
      a.push_back(base);
      a.push_back(base + 1U);
    }
  }
  std::mt19937 rng(seed);
  for (unsigned i = 0; i < n_random; ++i) a.push_back(rng());
  return a;
}

bool in_symmetric_range(q31 v) { return v != INT32_MIN; }

struct MaxErr {
  ld value = 0;
  void add(ld e) { value = std::fmax(value, std::fabs(e)); }
};
}  // namespace

// ---------------------------------------------------------------- Clarke

// clarke2: alpha is a copy (exact). beta = (a + 2b)/sqrt3 with K = round(2^31/sqrt3): error
// <= 0.5 (rounding) + |a + 2b| * |K - 2^31/sqrt3| / 2^31 <= 0.5 + 3 * 0.253 = 1.26 LSB.
TEST(Clarke2, ErrorVsDoubleWithinLsbBound) {
  const std::vector<q31> s = q31_samples(1500, 21);
  MaxErr ea, eb;
  for (q31 a : s) {
    for (q31 b : s) {
      const AlphaBeta r = clarke2(a, b);
      ASSERT_TRUE(in_symmetric_range(r.alpha) && in_symmetric_range(r.beta)) << a << " " << b;
      const ld sum = L(a) + 2 * L(b);
      const ld beta_ref = clamp_sym(sum / kSqrt3);
      ASSERT_EQ(L(r.alpha), clamp_sym(a)) << a;
      const ld err = r.beta - beta_ref;
      ASSERT_LE(std::fabs(err), 0.5L + std::fabs(sum) / kS * kErrInvSqrt3 + 1e-9L) << a << " " << b;
      ea.add(r.alpha - clamp_sym(a));
      eb.add(err);
    }
  }
  const double bound = static_cast<double>(0.5L + 3 * kErrInvSqrt3);
  EXPECT_LE(static_cast<double>(eb.value), bound);
  std::printf("clarke2: max |err| alpha %.3f LSB, beta %.3f LSB (bound %.3f)\n",
              static_cast<double>(ea.value), static_cast<double>(eb.value), bound);
}

// clarke3: alpha = a*K23 - (b + c)*K13 with K23 = round(2/3 2^31) (-1/3 LSB), K13 = round(1/3 2^31)
// (+1/3 LSB): the constants add -(a + b + c)/3 LSB, so error <= 0.5 + |a + b + c|/3 <= 1.5 LSB.
// beta = (b - c)/sqrt3: error <= 0.5 + |b - c| * 0.253 <= 1.01 LSB.
TEST(Clarke3, ErrorVsDoubleWithinLsbBound) {
  const std::vector<q31> s = q31_samples(120, 22);
  MaxErr ea, eb;
  for (q31 a : s) {
    for (q31 b : s) {
      for (q31 c : s) {
        const AlphaBeta r = clarke3(a, b, c);
        ASSERT_TRUE(in_symmetric_range(r.alpha) && in_symmetric_range(r.beta));
        const ld cm = L(a) + L(b) + L(c);
        const ld alpha_ref = clamp_sym((2 * L(a) - L(b) - L(c)) / 3);
        const ld beta_ref = clamp_sym((L(b) - L(c)) / kSqrt3);
        const ld e_a = r.alpha - alpha_ref;
        const ld e_b = r.beta - beta_ref;
        ASSERT_LE(std::fabs(e_a), 0.5L + std::fabs(cm) / (3 * kS) + 1e-9L) << a << " " << b << " " << c;
        ASSERT_LE(std::fabs(e_b), 0.5L + std::fabs(L(b) - L(c)) / kS * kErrInvSqrt3 + 1e-9L);
        ea.add(e_a);
        eb.add(e_b);
      }
    }
  }
  EXPECT_LE(static_cast<double>(ea.value), 1.5);
  EXPECT_LE(static_cast<double>(eb.value), static_cast<double>(0.5L + 2 * kErrInvSqrt3));
  std::printf("clarke3: max |err| alpha %.3f LSB (bound 1.5), beta %.3f LSB (bound %.3f)\n",
              static_cast<double>(ea.value), static_cast<double>(eb.value),
              static_cast<double>(0.5L + 2 * kErrInvSqrt3));
}

// With a + b + c = 0 exactly the two routines compute the same integers: bit-exact agreement.
TEST(Clarke, TwoAndThreeCurrentsAgreeExactlyWhenBalanced) {
  std::mt19937 rng(23);
  std::vector<std::pair<q31, q31>> ab = {{0, 0}, {kQ31Max, kQ31Min}, {kQ31Min, kQ31Max}, {kQ31Half, kQ31Half - 1},
                                         {INT32_MIN, kQ31Max}, {kQ31Max, 0}, {0, INT32_MIN + 1}};
  for (int i = 0; i < 1000000; ++i) ab.emplace_back(static_cast<q31>(rng()), static_cast<q31>(rng()));
  int n = 0;
  for (auto [a, b] : ab) {
    const std::int64_t c = -std::int64_t{a} - b;
    if (c < INT32_MIN || c > INT32_MAX) continue;  // the third current would not be a Q31 value
    const AlphaBeta r2 = clarke2(a, b);
    const AlphaBeta r3 = clarke3(a, b, static_cast<q31>(c));
    ASSERT_EQ(r2.alpha, r3.alpha) << a << " " << b;
    ASSERT_EQ(r2.beta, r3.beta) << a << " " << b;
    ++n;
  }
  EXPECT_GT(n, 700000);
}

// A common mode m added to all three currents changes beta not at all (b - c unchanged) and
// alpha by m*(K23 - 2 K13) = -m raw in the accumulator, i.e. at most 1 LSB after rounding.
TEST(Clarke3, RejectsCommonMode) {
  std::mt19937 rng(24);
  int max_da = 0;
  for (int i = 0; i < 500000; ++i) {
    const q31 a = static_cast<q31>(rng()) / 4;
    const q31 b = static_cast<q31>(rng()) / 4;
    const q31 c = -a - b;  // |c| < 2^30: fits
    const q31 m = static_cast<q31>(rng()) / 4;  // common mode up to 0.25 (offset, noise)
    const AlphaBeta r0 = clarke3(a, b, c);
    const AlphaBeta rm = clarke3(a + m, b + m, c + m);
    ASSERT_EQ(r0.beta, rm.beta);
    ASSERT_LE(std::abs(r0.alpha - rm.alpha), 1);
    max_da = std::max(max_da, std::abs(r0.alpha - rm.alpha));
  }
  // Pure common mode, the whole range including -1.0: beta = 0, |alpha| <= 1 LSB.
  for (q31 m : q31_samples(10000, 25)) {
    const AlphaBeta r = clarke3(m, m, m);
    ASSERT_EQ(r.beta, 0) << m;
    ASSERT_LE(std::abs(r.alpha), 1) << m;
  }
  std::printf("clarke3 common mode: max alpha change %d LSB (bound 1), beta change 0\n", max_da);
}

TEST(Clarke, SaturatesAtBothEndsAndAtMinusOne) {
  EXPECT_EQ(clarke2(INT32_MIN, 0).alpha, kQ31Min);
  EXPECT_EQ(clarke2(INT32_MIN, INT32_MIN).beta, kQ31Min);  // -3/sqrt3
  EXPECT_EQ(clarke2(kQ31Max, kQ31Max).beta, kQ31Max);      // +3/sqrt3
  EXPECT_EQ(clarke2(kQ31Max, kQ31Max).alpha, kQ31Max);
  EXPECT_EQ(clarke3(kQ31Max, kQ31Min, kQ31Min).alpha, kQ31Max);    // 4/3
  EXPECT_EQ(clarke3(INT32_MIN, kQ31Max, kQ31Max).alpha, kQ31Min);  // -4/3
  EXPECT_EQ(clarke3(0, kQ31Max, INT32_MIN).beta, kQ31Max);         // 2/sqrt3
  EXPECT_EQ(clarke3(0, INT32_MIN, kQ31Max).beta, kQ31Min);
  // -1.0 is -1.0: clarke3(-1, 1/2, 1/2) = (-1, 0) exactly, saturated to the symmetric -1.
  EXPECT_EQ(clarke3(INT32_MIN, kQ31Half, kQ31Half).alpha, kQ31Min);
  EXPECT_EQ(clarke3(INT32_MIN, kQ31Half, kQ31Half).beta, 0);
}

// Amplitude invariance: balanced currents of amplitude A give |(alpha, beta)| = A. The inputs are
// rounded to Q31 (0.5 LSB each: |d alpha| <= 2/3, |d beta| <= 0.58) plus the routine's bound
// (1.5 and 1.01 LSB) -> | |ab| - A | <= 2.17 + 1.59 = 3.76 LSB.
TEST(Clarke, BalancedCurrentsKeepTheirAmplitude) {
  std::mt19937 rng(26);
  std::uniform_real_distribution<double> amp(0.0, 0.999), ang(0.0, 6.283185307179586);
  MaxErr e;
  for (int i = 0; i < 500000; ++i) {
    const ld A = amp(rng);
    const ld th = ang(rng);
    auto q = [](ld x) { return static_cast<q31>(std::llround(x * kS)); };
    const q31 a = q(A * std::cos(th));
    const q31 b = q(A * std::cos(th - kTwoPi / 3));
    const q31 c = q(A * std::cos(th + kTwoPi / 3));
    const AlphaBeta r = clarke3(a, b, c);
    const ld err = std::hypot(L(r.alpha), L(r.beta)) - A * kS;
    ASSERT_LE(std::fabs(err), 3.76L) << i;
    e.add(err);
  }
  std::printf("clarke3 balanced amplitude: max | |ab| - A | %.3f LSB (bound 3.76)\n", static_cast<double>(e.value));
}

// ---------------------------------------------------------------- Park / inverse Park

// Against the double-precision rotation by the SAME sin/cos values: one rounding, 0.5 LSB.
// Against the true angle the sincos error enters: |err| <= 0.5 + (|x| |dcos| + |y| |dsin|) / 2^31.
TEST(Park, ErrorVsDoubleOverAllTableBoundaries) {
  const std::vector<angle_q32> angles = angle_samples(20000, 31);
  std::vector<q31> s = {0, 1, -1, kQ31Max, kQ31Min, INT32_MIN, kQ31Half, -kQ31Half, 1518500250};
  std::mt19937 rng(32);
  for (int i = 0; i < 12; ++i) s.push_back(static_cast<q31>(rng()));
  MaxErr e_same, e_true, e_inv_same, e_inv_true;
  for (angle_q32 th : angles) {
    const SinCos sc = sincos(th);
    const ld x = static_cast<ld>(th) * (kTwoPi / 4294967296.0L);
    const ld c_true = std::cos(x) * kS, s_true = std::sin(x) * kS;
    const ld dc = std::fabs(sc.cos - c_true), ds = std::fabs(sc.sin - s_true);
    for (q31 u : s) {
      for (q31 w : s) {
        // park
        const DQ dq = park(AlphaBeta{u, w}, sc);
        ASSERT_TRUE(in_symmetric_range(dq.d) && in_symmetric_range(dq.q));
        const ld d_ref = clamp_sym((L(u) * sc.cos + L(w) * sc.sin) / kS);
        const ld q_ref = clamp_sym((L(w) * sc.cos - L(u) * sc.sin) / kS);
        ASSERT_LE(std::fabs(dq.d - d_ref), 0.5L) << th << " " << u << " " << w;
        ASSERT_LE(std::fabs(dq.q - q_ref), 0.5L) << th << " " << u << " " << w;
        e_same.add(dq.d - d_ref);
        e_same.add(dq.q - q_ref);
        const ld d_t = clamp_sym((L(u) * c_true + L(w) * s_true) / kS);
        const ld q_t = clamp_sym((L(w) * c_true - L(u) * s_true) / kS);
        const ld bound_d = 0.5L + (std::fabs(L(u)) * dc + std::fabs(L(w)) * ds) / kS + 1e-9L;
        const ld bound_q = 0.5L + (std::fabs(L(w)) * dc + std::fabs(L(u)) * ds) / kS + 1e-9L;
        ASSERT_LE(std::fabs(dq.d - d_t), bound_d);
        ASSERT_LE(std::fabs(dq.q - q_t), bound_q);
        e_true.add(dq.d - d_t);
        e_true.add(dq.q - q_t);
        // inverse park, same inputs read as (d, q)
        const AlphaBeta ab = inv_park(DQ{u, w}, sc);
        ASSERT_TRUE(in_symmetric_range(ab.alpha) && in_symmetric_range(ab.beta));
        const ld a_ref = clamp_sym((L(u) * sc.cos - L(w) * sc.sin) / kS);
        const ld b_ref = clamp_sym((L(u) * sc.sin + L(w) * sc.cos) / kS);
        ASSERT_LE(std::fabs(ab.alpha - a_ref), 0.5L);
        ASSERT_LE(std::fabs(ab.beta - b_ref), 0.5L);
        e_inv_same.add(ab.alpha - a_ref);
        e_inv_same.add(ab.beta - b_ref);
        const ld a_t = clamp_sym((L(u) * c_true - L(w) * s_true) / kS);
        const ld b_t = clamp_sym((L(u) * s_true + L(w) * c_true) / kS);
        ASSERT_LE(std::fabs(ab.alpha - a_t), 0.5L + (std::fabs(L(u)) * dc + std::fabs(L(w)) * ds) / kS + 1e-9L);
        ASSERT_LE(std::fabs(ab.beta - b_t), 0.5L + (std::fabs(L(u)) * ds + std::fabs(L(w)) * dc) / kS + 1e-9L);
        e_inv_true.add(ab.alpha - a_t);
        e_inv_true.add(ab.beta - b_t);
      }
    }
  }
  std::printf("park: max |err| %.3f LSB vs same sin/cos (bound 0.5), %.3f LSB vs true angle\n",
              static_cast<double>(e_same.value), static_cast<double>(e_true.value));
  std::printf("inv_park: max |err| %.3f LSB vs same sin/cos (bound 0.5), %.3f LSB vs true angle\n",
              static_cast<double>(e_inv_same.value), static_cast<double>(e_inv_true.value));
}

TEST(Park, SaturatesAndCardinalAngles) {
  const SinCos s0 = sincos(0), s90 = sincos(kAngleQuarter), s180 = sincos(kAngleHalf),
               sm90 = sincos(3U * kAngleQuarter), s45 = sincos(kAngleQuarter / 2U);
  // -1.0 input at 0 deg: -1 * (1 - 2^-31) = -1 + 2^-31 = kQ31Min exactly.
  EXPECT_EQ(park(AlphaBeta{INT32_MIN, 0}, s0).d, kQ31Min);
  EXPECT_EQ(park(AlphaBeta{INT32_MIN, 0}, s0).q, 0);
  // 180 deg flips -1.0 to +1 - 2^-31; 90 deg maps beta onto d.
  EXPECT_EQ(park(AlphaBeta{INT32_MIN, 0}, s180).d, kQ31Max);
  EXPECT_EQ(park(AlphaBeta{0, INT32_MIN}, s90).d, kQ31Min);
  EXPECT_EQ(park(AlphaBeta{0, INT32_MIN}, sm90).d, kQ31Max);
  EXPECT_EQ(park(AlphaBeta{kQ31Max, 0}, s90).q, kQ31Min + 1);  // -(1-2^-31)^2 rounds to -1 + 2^-30
  // |(-1, -1)| = sqrt2 at 45 deg: d saturates to the symmetric -1, q ~ 0.
  EXPECT_EQ(park(AlphaBeta{INT32_MIN, INT32_MIN}, s45).d, kQ31Min);
  EXPECT_LE(std::abs(park(AlphaBeta{INT32_MIN, INT32_MIN}, s45).q), 4);
  EXPECT_EQ(park(AlphaBeta{kQ31Max, kQ31Max}, s45).d, kQ31Max);
  EXPECT_EQ(inv_park(DQ{INT32_MIN, INT32_MIN}, s45).beta, kQ31Min);
  EXPECT_EQ(inv_park(DQ{kQ31Max, kQ31Max}, s45).beta, kQ31Max);
  EXPECT_EQ(inv_park(DQ{INT32_MIN, 0}, s180).alpha, kQ31Max);
}

// Magnitude: the rotation scales by |sc| (1 +- ~2^-30 from sincos) and the two roundings add an
// error vector of length <= 0.5 sqrt2: | |dq| - |ab| | <= |ab| | |sc| - 1 | + 0.71 LSB.
// Round trip inv_park(park(x)) = |sc|^2 x + R^T e1 + e2: per component
// |err| <= |x_i| | |sc|^2 - 1 | + 0.5 (|c| + |s|) + 0.5 <= ... + 1.21 LSB.
TEST(Park, MagnitudePreservedAndRoundTrip) {
  const std::vector<angle_q32> angles = angle_samples(200000, 33);
  std::mt19937 rng(34);
  MaxErr e_mag, e_rt;
  for (angle_q32 th : angles) {
    const SinCos sc = sincos(th);
    const ld n = std::hypot(L(sc.cos), L(sc.sin)) / kS;
    // Inputs inside |x| <= 0.999 so no output saturates.
    std::uniform_int_distribution<q31> comp(-1516000000, 1516000000);  // |x| <= 0.706 sqrt2 < 0.999
    for (int k = 0; k < 4; ++k) {
      const q31 x = comp(rng);
      const q31 y = k == 0 ? 0 : comp(rng);
      const DQ dq = park(AlphaBeta{x, y}, sc);
      const ld m_in = std::hypot(L(x), L(y));
      const ld m_out = std::hypot(L(dq.d), L(dq.q));
      const ld err_mag = m_out - m_in;
      ASSERT_LE(std::fabs(err_mag), m_in * std::fabs(n - 1) + 0.7072L) << th;
      e_mag.add(err_mag);
      const AlphaBeta back = inv_park(dq, sc);
      const ld rot = 0.5L * (std::fabs(L(sc.cos)) + std::fabs(L(sc.sin))) / kS + 0.5L;
      ASSERT_LE(std::fabs(back.alpha - L(x)), std::fabs(L(x)) * std::fabs(n * n - 1) + rot + 1e-9L) << th;
      ASSERT_LE(std::fabs(back.beta - L(y)), std::fabs(L(y)) * std::fabs(n * n - 1) + rot + 1e-9L) << th;
      e_rt.add(back.alpha - L(x));
      e_rt.add(back.beta - L(y));
    }
  }
  // With sincos's |sc| within 4e-9 of 1 (its own test), the totals are <= 0.71 + 8.6 and
  // <= 1.21 + 17 LSB; assert those as the global bounds.
  EXPECT_LE(static_cast<double>(e_mag.value), 0.71 + 8.6);
  EXPECT_LE(static_cast<double>(e_rt.value), 1.21 + 17.2);
  std::printf("park magnitude: max | |dq| - |ab| | %.3f LSB; inv_park(park(x)) - x: max %.3f LSB\n",
              static_cast<double>(e_mag.value), static_cast<double>(e_rt.value));
}

// ---------------------------------------------------------------- SVPWM

namespace {
struct SvRef {
  ld duty[3];  // clipped to [0, 1]
  ld spread;   // max - min of the phase voltages (clip iff > 1)
  ld v[3];
};
SvRef sv_ref(q31 alpha, q31 beta) {
  const ld a = alpha / kS, b = beta / kS;
  SvRef r{};
  r.v[0] = a;
  r.v[1] = -a / 2 + kSqrt3 / 2 * b;
  r.v[2] = -a / 2 - kSqrt3 / 2 * b;
  const ld mx = std::fmax(r.v[0], std::fmax(r.v[1], r.v[2]));
  const ld mn = std::fmin(r.v[0], std::fmin(r.v[1], r.v[2]));
  r.spread = mx - mn;
  for (int k = 0; k < 3; ++k) r.duty[k] = std::fmin(1.0L, std::fmax(0.0L, 0.5L + r.v[k] - (mx + mn) / 2));
  return r;
}
std::uint16_t cmp_of(const Compare3& c, int k) { return k == 0 ? c.a : (k == 1 ? c.b : c.c); }

// Duty error before the final rounding: sqrt3/2 quantised (0.38 LSB of Q31, times |beta| <= 1)
// moves v_b, v_c by d <= 0.38 2^-31 (+2^-62 floor); the duty moves by <= 2d; the duty's own
// rounding to Q2.30 adds 2^-31. So |compare - duty P| <= 0.5 + P (2 * 0.39 + 1) 2^-31 ticks.
ld sv_eps(unsigned period) { return period * (2 * (kErrSqrt3Half + 0.01L) + 1.0L) / kS; }
// The clip decision can differ from the double reference only when |spread - 1| <= 2d.
constexpr ld kClipBand = 1e-9L;
}  // namespace

TEST(Svpwm, DutiesWithinPeriodAndErrorVsDouble) {
  std::mt19937 rng(41);
  const std::vector<q31> s = q31_samples(300, 42);
  const std::vector<unsigned> periods = {0, 1, 2, 3, 4, 5, 7, 100, 1000, 4249, 4250, 8500, 32768, 65534, 65535};
  ld max_err = 0;
  long clip_mismatch_outside_band = 0, clip_mismatch_in_band = 0, n = 0;
  auto check = [&](q31 alpha, q31 beta, unsigned period) {
    const SvpwmOut o = svpwm(AlphaBeta{alpha, beta}, static_cast<std::uint16_t>(period));
    const SvRef r = sv_ref(alpha, beta);
    for (int k = 0; k < 3; ++k) {
      const unsigned c = cmp_of(o.compare, k);
      ASSERT_LE(c, period) << alpha << " " << beta << " " << period;
      const ld err = c - r.duty[k] * period;
      ASSERT_LE(std::fabs(err), 0.5L + sv_eps(period) + 1e-9L) << alpha << " " << beta << " " << period << " leg " << k;
      max_err = std::fmax(max_err, std::fabs(err));
    }
    const bool ref_clip = r.spread > 1;
    if (ref_clip != o.clipped) {
      (std::fabs(r.spread - 1) > kClipBand ? clip_mismatch_outside_band : clip_mismatch_in_band)++;
    }
    ++n;
  };
  for (q31 a : s)
    for (q31 b : s)
      for (unsigned p : {1000U, 65535U, 3U}) check(a, b, p);
  for (int i = 0; i < 2000000; ++i) {
    const unsigned p = i % 4 ? rng() & 0xFFFFU : periods[static_cast<std::size_t>(i) % periods.size()];
    check(static_cast<q31>(rng()), static_cast<q31>(rng()), p);
  }
  EXPECT_EQ(clip_mismatch_outside_band, 0);
  const double bound = static_cast<double>(0.5L + sv_eps(65535));
  EXPECT_LE(static_cast<double>(max_err), bound);
  std::printf("svpwm: %ld vectors, max |compare - duty*P| %.6f ticks (bound %.6f at P = 65535); "
              "clip flag differs from double only within %.0e of the hexagon: %ld times\n",
              n, static_cast<double>(max_err), bound, static_cast<double>(kClipBand), clip_mismatch_in_band);
}

TEST(Svpwm, ZeroVectorIsHalfPeriodTiesUp) {
  for (unsigned p : {0U, 1U, 2U, 3U, 4U, 5U, 99U, 100U, 4249U, 4250U, 65534U, 65535U}) {
    const SvpwmOut o = svpwm(AlphaBeta{0, 0}, static_cast<std::uint16_t>(p));
    const unsigned half = (p + 1U) / 2U;  // round(P/2), ties toward +inf
    EXPECT_EQ(o.compare.a, half) << p;
    EXPECT_EQ(o.compare.b, half) << p;
    EXPECT_EQ(o.compare.c, half) << p;
    EXPECT_FALSE(o.clipped);
  }
}

// On the alpha axis the hexagon vertex is alpha = 2/3 (spread 3 alpha / 2 = 1) and the
// arithmetic is exact (no irrational constant): 1431655765 < 2/3 2^31 < 1431655766.
TEST(Svpwm, ExactClipFlagAtTheHexagonVertexOnAlpha) {
  for (unsigned p : {1U, 2U, 3U, 1000U, 4250U, 65535U}) {
    const auto P = static_cast<std::uint16_t>(p);
    const SvpwmOut in = svpwm(AlphaBeta{1431655765, 0}, P);
    EXPECT_FALSE(in.clipped);
    EXPECT_EQ(in.compare.a, p);  // duty 1 - 2^-33 -> rounds to 1 in Q2.30 -> P
    EXPECT_EQ(in.compare.b, 0U);
    EXPECT_EQ(in.compare.c, 0U);
    EXPECT_TRUE(svpwm(AlphaBeta{1431655766, 0}, P).clipped);
    const SvpwmOut neg = svpwm(AlphaBeta{-1431655765, 0}, P);
    EXPECT_FALSE(neg.clipped);
    EXPECT_EQ(neg.compare.a, 0U);
    EXPECT_EQ(neg.compare.b, p);
    EXPECT_EQ(neg.compare.c, p);
    EXPECT_TRUE(svpwm(AlphaBeta{-1431655766, 0}, P).clipped);
    // Clipped: the legs are held at the rails, never beyond.
    const SvpwmOut full = svpwm(AlphaBeta{kQ31Max, INT32_MIN}, P);
    EXPECT_TRUE(full.clipped);
    EXPECT_LE(full.compare.a, p);
  }
  // On the beta axis (an edge midpoint, |v| = 1/sqrt3 = 1239850262.25 LSB) the boundary passes
  // through sqrt3/2 in Q1.31: it falls at (2^61 + 2) / K = 1239850262.5, the same integer split.
  EXPECT_FALSE(svpwm(AlphaBeta{0, 1239850262}, 1000).clipped);
  EXPECT_TRUE(svpwm(AlphaBeta{0, 1239850263}, 1000).clipped);
  EXPECT_FALSE(svpwm(AlphaBeta{0, -1239850262}, 1000).clipped);
  EXPECT_TRUE(svpwm(AlphaBeta{0, -1239850263}, 1000).clipped);
}

// The whole hexagon: in every direction the spread max - min is linear in |v|, so the boundary
// radius is R = |v| / spread. 4 LSB inside -> no clip, 4 LSB outside -> clip (margin: 0.7 LSB
// input rounding + the ~1 LSB shift of the boundary by sqrt3/2's quantisation).
TEST(Svpwm, ClipFlagFollowsTheHexagonInEveryDirection) {
  for (int i = 0; i < 100000; ++i) {
    const ld th = kTwoPi * i / 100000;
    const SvRef unit = sv_ref(static_cast<q31>(std::llround(kS / 2 * std::cos(th))),
                              static_cast<q31>(std::llround(kS / 2 * std::sin(th))));
    const ld R = kS / 2 / unit.spread;  // boundary radius in LSB (1/sqrt3 ... 2/3)
    for (ld dr : {-4.0L, 4.0L}) {
      const q31 a = static_cast<q31>(std::llround((R + dr) * std::cos(th)));
      const q31 b = static_cast<q31>(std::llround((R + dr) * std::sin(th)));
      const SvpwmOut o = svpwm(AlphaBeta{a, b}, 4250);
      ASSERT_EQ(o.clipped, dr > 0) << i << " R " << static_cast<double>(R);
      if (!o.clipped) {  // on the hexagon edge the outer legs sit at the rails
        const unsigned hi = std::max({o.compare.a, o.compare.b, o.compare.c});
        const unsigned lo = std::min({o.compare.a, o.compare.b, o.compare.c});
        ASSERT_EQ(hi, 4250U);
        ASSERT_EQ(lo, 0U);
      }
    }
  }
}

// Linear range: the circle |v| = 1/sqrt3 is the hexagon's inscribed circle. Just inside it, at
// every angle, nothing clips and the line-to-line voltages are reproduced: each compare is within
// 0.5 + eps ticks of duty P, so a difference of two within 1 + 2 eps ticks.
// Just outside it, in the edge-midpoint directions (30 + 60k deg), it clips. In the VERTEX
// directions (0 + 60k deg, the active vectors) the hexagon reaches 2/3, so just outside 1/sqrt3
// it still does not clip (the brief's "vertex direction -> clip" is geometrically the edge case).
TEST(Svpwm, LinearRangeBoundaryInscribedCircle) {
  const ld r_lin = kS / kSqrt3;  // in LSB
  ld max_ll = 0;
  for (unsigned p : {3U, 1000U, 4250U, 65535U}) {
    const auto P = static_cast<std::uint16_t>(p);
    for (int i = 0; i < 65536 + 12; ++i) {
      // a dense sweep plus the 12 directions k * 30 deg exactly
      const ld th = i < 65536 ? kTwoPi * i / 65536 : kTwoPi * (i - 65536) / 12;
      const ld r = r_lin - 8;  // 8 LSB inside: above the 0.7 LSB input rounding + clip band
      const q31 a = static_cast<q31>(std::llround(r * std::cos(th)));
      const q31 b = static_cast<q31>(std::llround(r * std::sin(th)));
      const SvpwmOut o = svpwm(AlphaBeta{a, b}, P);
      ASSERT_FALSE(o.clipped) << i << " " << p;
      const SvRef ref = sv_ref(a, b);
      for (int k = 0; k < 3; ++k) {
        const int j = (k + 1) % 3;
        const ld ll = (L(cmp_of(o.compare, k)) - cmp_of(o.compare, j)) - (ref.v[k] - ref.v[j]) * p;
        ASSERT_LE(std::fabs(ll), 1 + 2 * sv_eps(p) + 1e-9L) << i << " " << p;
        max_ll = std::fmax(max_ll, std::fabs(ll));
      }
    }
    for (int k = 0; k < 6; ++k) {
      const ld edge = kTwoPi * (2 * k + 1) / 12;  // 30, 90, ... deg
      const ld vert = kTwoPi * k / 6;             // 0, 60, ... deg
      const ld r = r_lin + 8;
      EXPECT_TRUE(svpwm(AlphaBeta{static_cast<q31>(std::llround(r * std::cos(edge))),
                                  static_cast<q31>(std::llround(r * std::sin(edge)))},
                        P)
                      .clipped)
          << k;
      EXPECT_FALSE(svpwm(AlphaBeta{static_cast<q31>(std::llround(r * std::cos(vert))),
                                   static_cast<q31>(std::llround(r * std::sin(vert)))},
                         P)
                       .clipped)
          << k;
      // ... and clips just beyond the vertex at 2/3.
      const ld rv = kS * 2 / 3 + 8;
      EXPECT_TRUE(svpwm(AlphaBeta{static_cast<q31>(std::llround(rv * std::cos(vert))),
                                  static_cast<q31>(std::llround(rv * std::sin(vert)))},
                        P)
                      .clipped)
          << k;
    }
  }
  std::printf("svpwm linear range: max line-to-line error %.6f ticks (bound 1 + 2 eps)\n",
              static_cast<double>(max_ll));
}

// ---------------------------------------------------------------- Voltage limit

namespace {
std::uint64_t sq(q31 v) { return static_cast<std::uint64_t>(std::int64_t{v} * v); }
}  // namespace

// limited is exactly d^2 + q^2 > v_max^2 (integers); inside -> unchanged; outside -> on or
// inside the circle and at most 1 LSB inside it: v_max^2 - |v|^2 = X - floor(sqrt X)^2 <= 2 q,
// so v_max - |v| <= 2 q / (v_max + |v|) <= 1.
TEST(LimitVoltage, ExactFlagInsideUnchangedOutsideOnTheCircle) {
  std::mt19937 rng(51);
  const std::vector<q31> s = q31_samples(200, 52);
  std::vector<q31> vmaxes = {1, 2, 3, kQ31Max, kQ31Max - 1, kQ31Half, 1239850262, 1000};
  for (int i = 0; i < 40; ++i) vmaxes.push_back(static_cast<q31>(rng() >> 1U) | 1);
  ld max_gap = 0;
  long n_lim = 0, n_in = 0;
  auto check = [&](q31 d, q31 q, q31 vm) {
    const VoltageLimitOut o = limit_voltage(DQ{d, q}, vm);
    const bool outside = sq(d) + sq(q) > sq(vm);  // exact: < 2^63 + 2^62 fits uint64
    ASSERT_EQ(o.limited, outside) << d << " " << q << " " << vm;
    ASSERT_TRUE(in_symmetric_range(o.v.d) && in_symmetric_range(o.v.q));
    ASSERT_LE(sq(o.v.d) + sq(o.v.q), sq(vm)) << d << " " << q << " " << vm;  // never outside
    if (!outside) {
      ASSERT_EQ(o.v.d, d);
      ASSERT_EQ(o.v.q, q);
      ++n_in;
      return;
    }
    ++n_lim;
    const ld gap = vm - std::hypot(L(o.v.d), L(o.v.q));
    ASSERT_LE(gap, 1.0L + 1e-9L) << d << " " << q << " " << vm;
    max_gap = std::fmax(max_gap, gap);
    if (std::abs(std::int64_t{d}) >= vm) {  // d priority: d clamped, no room for q
      ASSERT_EQ(o.v.d, d < 0 ? -vm : vm);
      ASSERT_EQ(o.v.q, 0);
    } else {
      ASSERT_EQ(o.v.d, d);
      ASSERT_TRUE((q < 0 && o.v.q <= 0) || (q > 0 && o.v.q >= 0));
      ASSERT_EQ(std::uint64_t{static_cast<std::uint32_t>(std::abs(o.v.q))}, std::uint64_t{isqrt64(sq(vm) - sq(d))});
    }
  };
  for (q31 vm : vmaxes)
    for (q31 d : s)
      for (q31 q : s) check(d, q, vm);
  for (int i = 0; i < 1000000; ++i) {
    const q31 vm = static_cast<q31>(rng() >> (1U + rng() % 8U)) | 1;
    check(static_cast<q31>(rng()) >> (rng() % 4U), static_cast<q31>(rng()) >> (rng() % 4U), vm);
  }
  EXPECT_GT(n_lim, 100000);
  EXPECT_GT(n_in, 100000);
  std::printf("limit_voltage: %ld limited, %ld inside; max v_max - |v| when limited %.3f LSB (bound 1)\n",
              n_lim, n_in, static_cast<double>(max_gap));
}

// At the circle itself: a point exactly on it is not limited; one LSB further out is.
TEST(LimitVoltage, FlagExactAtTheCircle) {
  const q31 k = 1 << 28;
  EXPECT_FALSE(limit_voltage(DQ{3 * k, 4 * k}, 5 * k).limited);  // 3-4-5: exactly on the circle
  EXPECT_FALSE(limit_voltage(DQ{-3 * k, -4 * k}, 5 * k).limited);
  const VoltageLimitOut o = limit_voltage(DQ{3 * k, 4 * k + 1}, 5 * k);
  EXPECT_TRUE(o.limited);
  EXPECT_EQ(o.v.d, 3 * k);
  EXPECT_EQ(o.v.q, 4 * k);
  std::mt19937 rng(53);
  for (int i = 0; i < 300000; ++i) {
    const q31 vm = static_cast<q31>(rng() >> 1U) | 1;
    const q31 d = static_cast<q31>(static_cast<std::int64_t>(static_cast<std::int32_t>(rng())) * vm / 2147483648LL);
    const auto q0 = static_cast<q31>(isqrt64(sq(vm) - sq(d)));  // largest q on or inside
    ASSERT_FALSE(limit_voltage(DQ{d, q0}, vm).limited);
    ASSERT_FALSE(limit_voltage(DQ{d, -q0}, vm).limited);
    if (q0 < kQ31Max) {
      const VoltageLimitOut up = limit_voltage(DQ{d, q0 + 1}, vm);
      ASSERT_TRUE(up.limited);
      ASSERT_EQ(up.v.q, q0);
      ASSERT_EQ(limit_voltage(DQ{d, -q0 - 1}, vm).v.q, -q0);
    }
  }
}

TEST(LimitVoltage, DPriorityAndExtremes) {
  const q31 vm = kQ31Half;
  VoltageLimitOut o = limit_voltage(DQ{kQ31Half + 1, 5}, vm);
  EXPECT_TRUE(o.limited);
  EXPECT_EQ(o.v.d, vm);
  EXPECT_EQ(o.v.q, 0);
  o = limit_voltage(DQ{INT32_MIN, INT32_MIN}, vm);
  EXPECT_TRUE(o.limited);
  EXPECT_EQ(o.v.d, -vm);
  EXPECT_EQ(o.v.q, 0);
  o = limit_voltage(DQ{vm, 1}, vm);  // |d| = v_max: no room for q
  EXPECT_TRUE(o.limited);
  EXPECT_EQ(o.v.d, vm);
  EXPECT_EQ(o.v.q, 0);
  o = limit_voltage(DQ{INT32_MIN, 0}, kQ31Max);  // -1.0 is outside the symmetric circle
  EXPECT_TRUE(o.limited);
  EXPECT_EQ(o.v.d, kQ31Min);
  o = limit_voltage(DQ{0, INT32_MIN}, kQ31Max);
  EXPECT_TRUE(o.limited);
  EXPECT_EQ(o.v.q, kQ31Min);
  EXPECT_EQ(o.v.d, 0);
  o = limit_voltage(DQ{kQ31Max, 0}, kQ31Max);
  EXPECT_FALSE(o.limited);
  EXPECT_EQ(o.v.d, kQ31Max);
  // v_max <= 0 (outside the contract): the zero vector, flagged when the request was not zero.
  o = limit_voltage(DQ{5, -5}, 0);
  EXPECT_TRUE(o.limited);
  EXPECT_EQ(o.v.d, 0);
  EXPECT_EQ(o.v.q, 0);
  EXPECT_FALSE(limit_voltage(DQ{0, 0}, -7).limited);
}
