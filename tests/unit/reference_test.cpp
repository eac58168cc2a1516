// Reference generator: fixed point vs a double-precision evaluation of the same blended profile,
// continuity of omega*, omega*', omega*'' across every corner, and the run-time speed command's
// acceleration and jerk limits.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "control/reference.h"

namespace {

using namespace hinf::ctl;
constexpr std::uint32_t kF = 20000U;  // PWM periods per second (the board's 20 kHz)
constexpr double kTs = 1.0 / kF;
constexpr double kW = 65536.0, kA = 4096.0, kJ = 256.0;  // Q16, Q12, Q8 scales

constexpr auto kPaperRpm = build_paper31<kF>(SpeedUnit::rpm);
constexpr auto kPaperRad = build_paper31<kF>(SpeedUnit::rad_s);
static_assert(kPaperRpm.ok && kPaperRad.ok, "paper profile builds");

// Independent double evaluation of the blended profile: (31) plus, per corner c with slope
// change da_c, the blend term da_c T_b H(u) with u = (t - t_c)/T_b + 1/2 and
// H(u) = 0 (u <= 0), u^3 - u^4/2 (0 < u < 1), u - 1/2 (u >= 1); derivatives accordingly.
struct D3 {
  double w, a, j;
};
D3 blended_double(double t, double unit, std::uint32_t nb) {
  const double tb = nb * kTs;
  D3 r{kPaper31Knots[0].value * unit, 0, 0};
  double a_prev = 0;
  const std::size_t K = sizeof kPaper31Knots / sizeof kPaper31Knots[0];
  for (std::size_t i = 0; i < K; ++i) {
    const double a_next =
        i + 1 < K ? (kPaper31Knots[i + 1].value - kPaper31Knots[i].value) * unit / (kPaper31Knots[i + 1].t_s - kPaper31Knots[i].t_s) : 0;
    const double da = a_next - a_prev;
    a_prev = a_next;
    if (da == 0) continue;
    const double tc = std::round(kPaper31Knots[i].t_s * kF) * kTs;
    const double u = (t - tc) / tb + 0.5;
    if (u <= 0) continue;
    if (u < 1) {
      r.w += da * tb * (u * u * u - 0.5 * u * u * u * u);
      r.a += da * (3 * u * u - 2 * u * u * u);
      r.j += da / tb * 6 * u * (1 - u);
    } else {
      r.w += da * tb * (u - 0.5);
      r.a += da;
    }
  }
  return r;
}

struct Err {
  double w = 0, a = 0, j = 0;
};

Err compare_paper(const RefTable<19>& tab, double unit) {
  const RefProfile p = tab.profile();
  const std::uint32_t nb = static_cast<std::uint32_t>(kPaper31BlendSeconds * kF + 0.5) & ~1U;
  RefCursor cur;
  Err e;
  for (std::uint32_t n = 0; n <= 11U * kF; ++n) {
    const RefSample s = ref_eval(p, n, cur);
    const D3 d = blended_double(n * kTs, unit, nb);
    e.w = std::max(e.w, std::fabs(s.omega_Q16_radps - d.w * kW));
    e.a = std::max(e.a, std::fabs(s.domega_Q12_radps2 - d.a * kA));
    e.j = std::max(e.j, std::fabs(s.d2omega_Q8_radps3 - d.j * kJ));
  }
  return e;
}

TEST(Reference, Paper31MatchesDoubleRpm) {
  const Err e = compare_paper(kPaperRpm, 2 * M_PI / 60);
  // Bounds in LSB of each format: omega0/a0/inc are rounded once per segment (0.5 LSB each),
  // the blend polynomial adds a few product roundings (each 0.5 LSB) and the s = k/Nb
  // reciprocal error (< 1e-6 relative); nothing accumulates across segments.
  EXPECT_LE(e.w, 2.0) << "omega, LSB of Q16";
  EXPECT_LE(e.a, 2.0) << "domega, LSB of Q12";
  EXPECT_LE(e.j, 2.0) << "d2omega, LSB of Q8";
  std::printf("paper31 rpm: max |error| omega %.3f LSB Q16 (%.2e rad/s), domega %.3f LSB Q12, d2omega %.3f LSB Q8\n",
              e.w, e.w / kW, e.a, e.j);
}

TEST(Reference, Paper31MatchesDoubleRadPerS) {
  const Err e = compare_paper(kPaperRad, 1.0);
  EXPECT_LE(e.w, 2.0);
  EXPECT_LE(e.a, 2.0);
  EXPECT_LE(e.j, 2.0);  // jerk up to 1.7e5 rad/s^3 here: still <= 2 LSB of Q8
  std::printf("paper31 rad/s: max |error| omega %.3f LSB Q16, domega %.3f LSB Q12, d2omega %.3f LSB Q8\n", e.w, e.a, e.j);
}

TEST(Reference, Paper31EqualsTheTableAwayFromCorners) {
  // Outside the +-10 ms blends the profile is (31) itself (rpm reading).
  const RefProfile p = kPaperRpm.profile();
  RefCursor cur;
  const struct {
    double t, rpm, rpm_s;
  } pts[] = {{0.25, 0, 0},      {1.0, 375, 750},      {2.5, 750, 0},    {4.0, 1125, 750}, {5.5, 1500, 0},
             {7.0, 375, -2250}, {8.0, -750, 0},       {9.25, -375, 1500}, {9.8, 0, 0},     {20.0, 0, 0}};
  for (const auto& q : pts) {
    const RefSample s = ref_eval(p, static_cast<std::uint32_t>(q.t * kF), cur);
    EXPECT_NEAR(s.omega_Q16_radps / kW, q.rpm * 2 * M_PI / 60, 3.0 / kW) << "t = " << q.t;
    EXPECT_NEAR(s.domega_Q12_radps2 / kA, q.rpm_s * 2 * M_PI / 60, 2.0 / kA) << "t = " << q.t;
    EXPECT_EQ(s.d2omega_Q8_radps3, 0) << "t = " << q.t;
  }
}

// Discrete continuity: the change per period of each quantity is bounded by the derivative
// above it times Ts plus a few LSB everywhere, in particular across every segment boundary.
// A jump of the size of a corner would exceed the bound by orders of magnitude.
void expect_continuous(const RefProfile& p, std::uint32_t n_end, double a_max, double j_max, double snap_max) {
  RefCursor cur;
  RefSample prev = ref_eval(p, p.seg[0].n_start, cur);
  double worst_w = 0, worst_a = 0, worst_j = 0;
  for (std::uint32_t n = p.seg[0].n_start + 1; n <= n_end; ++n) {
    const RefSample s = ref_eval(p, n, cur);
    worst_w = std::max(worst_w, std::fabs(s.omega_Q16_radps - prev.omega_Q16_radps) - a_max * kTs * kW);
    worst_a = std::max(worst_a, std::fabs(s.domega_Q12_radps2 - prev.domega_Q12_radps2) - j_max * kTs * kA);
    worst_j = std::max(worst_j, std::fabs(s.d2omega_Q8_radps3 - prev.d2omega_Q8_radps3) - snap_max * kTs * kJ);
    prev = s;
  }
  EXPECT_LE(worst_w, 3.0) << "omega jumps (LSB beyond a_max Ts)";
  EXPECT_LE(worst_a, 3.0) << "domega jumps (LSB beyond j_max Ts)";
  EXPECT_LE(worst_j, 3.0) << "d2omega jumps (LSB beyond snap_max Ts)";
}

TEST(Reference, Paper31ContinuousAcrossEveryCorner) {
  const double u = 2 * M_PI / 60, tb = 0.020;
  const double da_max = 2250 * u;                      // sharpest corner (6.5 s / 7.5 s)
  const double a_max = 2250 * u, j_max = 1.5 * da_max / tb, snap_max = 6 * da_max / (tb * tb);
  expect_continuous(kPaperRpm.profile(), 11U * kF, a_max, j_max, snap_max);
  // and explicitly: at every segment boundary, d2omega is ~0 on both sides (blend ends).
  const RefProfile p = kPaperRpm.profile();
  for (std::uint16_t i = 1; i < p.count; ++i) {
    RefCursor c;
    const std::uint32_t nbnd = p.seg[i].n_start;
    const RefSample before = ref_eval(p, nbnd - 1, c), at = ref_eval(p, nbnd, c);
    EXPECT_LE(std::abs(before.d2omega_Q8_radps3), j_max * 6 / 400 * kJ + 2) << "segment " << i;  // one period into a blend
    EXPECT_LE(std::abs(at.d2omega_Q8_radps3), j_max * 6 / 400 * kJ + 2) << "segment " << i;
    EXPECT_LE(std::abs(at.domega_Q12_radps2 - before.domega_Q12_radps2), j_max * kTs * kA + 3) << "segment " << i;
  }
}

TEST(Reference, CursorRestartsWhenTimeGoesBack) {
  const RefProfile p = kPaperRpm.profile();
  RefCursor a, b;
  const RefSample late = ref_eval(p, 150000, a);
  const RefSample early = ref_eval(p, 30000, a);  // back in time: restarts the search
  EXPECT_EQ(early.omega_Q16_radps, ref_eval(p, 30000, b).omega_Q16_radps);
  EXPECT_NE(late.omega_Q16_radps, early.omega_Q16_radps);
}

// The blend evaluation in its original all-int64 form (every product rounded to nearest, the
// sums in int64), for any segment and k: ref_eval's 32-bit fast path (s in [0, 1)) and its
// general path must both equal it bit for bit.
RefSample blend_model(const RefSegment& s, std::uint32_t k) {
  const auto k31 = static_cast<std::int32_t>(k < 0x7FFFFFFFU ? k : 0x7FFFFFFFU);
  std::int64_t om = std::int64_t{s.omega0_Q16_radps} * 65536 + std::int64_t{s.inc_Q32_radps} * k31;
  RefSample r{0, s.a0_Q12_radps2, 0};
  if (s.len_periods > 0U) {
    const auto x = static_cast<std::int32_t>((k * s.s_step_q52 + (std::uint64_t{1} << 20U)) >> 21U);
    auto mh = [](std::int32_t a, std::int32_t b) {
      return static_cast<std::int32_t>((std::int64_t{a} * b + (std::int64_t{1} << 30)) >> 31);
    };
    auto sub_wrap = [](std::int32_t a, std::int32_t b) {  // x < 0 (invalid tables): wraps
      return static_cast<std::int32_t>(static_cast<std::uint32_t>(a) - static_cast<std::uint32_t>(b));
    };
    const std::int32_t x2 = mh(x, x), x3 = mh(x2, x), x4 = mh(x2, x2);
    const std::int32_t p_om = sub_wrap(x3, x4 >> 1);
    const std::int64_t p_a64 = 3 * std::int64_t{x2} - 2 * std::int64_t{x3};
    const auto p_a = static_cast<std::int32_t>(p_a64 > 2147483647 ? 2147483647 : p_a64);
    const std::int32_t p_j = sub_wrap(x, x2);
    om += (std::int64_t{s.b_Q16_radps} * p_om + (std::int64_t{1} << 14)) >> 15;
    r.domega_Q12_radps2 = sat_i32(std::int64_t{s.a0_Q12_radps2} + ((std::int64_t{s.da_Q12_radps2} * p_a + (std::int64_t{1} << 30)) >> 31));
    r.d2omega_Q8_radps3 = static_cast<std::int32_t>((std::int64_t{s.jc6_Q8_radps3} * p_j + (std::int64_t{1} << 30)) >> 31);
  }
  r.omega_Q16_radps = sat_i32((om + (std::int64_t{1} << 15)) >> 16);
  return r;
}

TEST(Reference, BlendFastPathBitIdenticalToInt64Form) {
  // s = x / 2^31 set directly (k = 1, s_step = x 2^21): every x below 2^20 and above 2^31 - 2^20,
  // every 1021st x in between, powers of two +-1; random coefficients with the extremes mixed in.
  // Then random k and s_step (x < 0: the general path). The whole 2^31 range was checked once
  // off-line (same comparison, 0 mismatches).
  std::mt19937_64 g(20261215);
  auto coef = [&]() {
    const std::uint64_t v = g();
    switch (v & 7U) {
      case 0: return std::int32_t{2147483647};
      case 1: return static_cast<std::int32_t>(0x80000000U);
      case 2: return std::int32_t{-2147483647};
      default: return static_cast<std::int32_t>(v >> 32U);
    }
  };
  auto seg_with = [&](std::uint64_t s_step) {
    return RefSegment{0U, 400U, coef(), coef(), coef(), coef(), coef(), coef(), s_step};
  };
  std::vector<std::uint32_t> xs;
  for (std::uint32_t x = 0; x < (1U << 20U); ++x) xs.push_back(x);
  for (std::uint32_t x = 0x7FFFFFFFU - (1U << 20U); x <= 0x7FFFFFFFU; ++x) xs.push_back(x);
  for (std::uint32_t x = 1U << 20U; x < 0x7FFFFFFFU - (1U << 20U); x += 1021U) xs.push_back(x);
  for (unsigned b = 0; b < 31; ++b) {
    xs.push_back((1U << b) - 1U);
    xs.push_back(1U << b);
    xs.push_back((1U << b) + 1U);
  }
  long mismatches = 0;
  for (const std::uint32_t x : xs) {
    const RefSegment seg = seg_with(std::uint64_t{x} << 21U);
    RefCursor c;
    const RefSample a = ref_eval(RefProfile{&seg, 1}, 1U, c), m = blend_model(seg, 1U);
    if (a.omega_Q16_radps != m.omega_Q16_radps || a.domega_Q12_radps2 != m.domega_Q12_radps2 ||
        a.d2omega_Q8_radps3 != m.d2omega_Q8_radps3) {
      if (++mismatches < 5) ADD_FAILURE() << "x = " << x;
    }
  }
  for (int i = 0; i < 2000000; ++i) {
    const RefSegment seg = seg_with(g() >> (g() % 64U));
    const auto k = static_cast<std::uint32_t>(g() >> (g() % 64U));
    RefCursor c;
    const RefSample a = ref_eval(RefProfile{&seg, 1}, k, c), m = blend_model(seg, k);
    if (a.omega_Q16_radps != m.omega_Q16_radps || a.domega_Q12_radps2 != m.domega_Q12_radps2 ||
        a.d2omega_Q8_radps3 != m.d2omega_Q8_radps3) {
      if (++mismatches < 10) ADD_FAILURE() << "k = " << k << ", s_step = " << seg.s_step_q52;
    }
  }
  EXPECT_EQ(mismatches, 0);
}

TEST(Reference, ScaleIsExactForOneAndCloseOtherwise) {
  const RefSample s{123456789, -98765, 4321};
  const RefSample one = ref_scale(s, 1 << 24);
  EXPECT_EQ(one.omega_Q16_radps, s.omega_Q16_radps);
  EXPECT_EQ(one.domega_Q12_radps2, s.domega_Q12_radps2);
  EXPECT_EQ(one.d2omega_Q8_radps3, s.d2omega_Q8_radps3);
  const RefSample h = ref_scale(s, -(3 << 23));  // -1.5
  EXPECT_NEAR(h.omega_Q16_radps, -1.5 * s.omega_Q16_radps, 0.5);
  EXPECT_NEAR(h.domega_Q12_radps2, -1.5 * s.domega_Q12_radps2, 0.5);
}

TEST(Reference, BuilderRejectsOverlappingBlends) {
  constexpr Knot k[] = {{0.0, 0.0}, {0.5, 0.0}, {0.51, 10.0}, {1.0, 10.0}};  // 10 ms piece < 20 ms blend
  constexpr auto t = build_piecewise_linear(k, SpeedUnit::rad_s, kF, 400U);
  static_assert(!t.ok, "overlapping blends must be refused");
  constexpr Knot k2[] = {{0.0, 0.0}, {0.005, 10.0}, {1.0, 10.0}};  // blend would start before t = 0
  constexpr auto t2 = build_piecewise_linear(k2, SpeedUnit::rad_s, kF, 400U);
  static_assert(!t2.ok, "a blend before t = 0 must be refused");
  SUCCEED();
}

// ---- user speed command ----

struct PlanRun {
  double a_peak = 0, j_peak = 0;
  RefSample last{};
  std::uint32_t n_hold = 0;
};
PlanRun run_plan(const RefPlan& plan, std::uint32_t n0) {
  PlanRun r;
  RefCursor c;
  const RefProfile p = plan.profile();
  const std::uint32_t n_end = p.seg[p.count - 1].n_start + 100;
  for (std::uint32_t n = n0; n <= n_end; ++n) {
    const RefSample s = ref_eval(p, n, c);
    r.a_peak = std::max(r.a_peak, std::fabs(s.domega_Q12_radps2 / kA));
    r.j_peak = std::max(r.j_peak, std::fabs(s.d2omega_Q8_radps3 / kJ));
    r.last = s;
  }
  r.n_hold = p.seg[p.count - 1].n_start;
  return r;
}

TEST(Reference, SpeedCommandRespectsAccelerationAndJerkLimits) {
  struct Case {
    double w0, a0, target, a_max, j_max;
  } cases[] = {
      {0, 0, 100, 500, 2e4},        // long move: a_max reached (trapezoid)
      {0, 0, 5, 500, 2e4},          // short move: triangle, a_max not reached
      {50, 0, -120, 300, 5e3},      // reverse
      {20, 400, 10, 500, 2e4},      // retarget while accelerating away from the target
      {20, -250, 200, 500, 1e5},    // retarget while decelerating
      {157.08, 0, 157.08, 500, 2e4},// no move
      {0, 450, 100, 500, 2e4},      // retarget while accelerating towards it: straight to a_max
      {30, 400, 31, 500, 2e4},      // ... but it would overshoot: to zero first, then back
      {10, -20, 10.01, 500, 1e5},   // a tiny move from a small deceleration
  };
  for (const Case& c : cases) {
    RefPlan plan{};
    const RefSample start{static_cast<std::int32_t>(std::lround(c.w0 * kW)), static_cast<std::int32_t>(std::lround(c.a0 * kA)), 0};
    const RefLimits lim{static_cast<std::int32_t>(std::lround(c.a_max * kA)), static_cast<std::int32_t>(std::lround(c.j_max * kJ))};
    const std::int32_t target = static_cast<std::int32_t>(std::lround(c.target * kW));
    ASSERT_EQ(plan_speed_command(start, 1000, target, lim, kF, plan), PlanStatus::kOk);
    const PlanRun r = run_plan(plan, 1000);
    // Limits hold up to the LSB of the format (the peak is computed from rounded-up durations).
    EXPECT_LE(r.a_peak, std::max(c.a_max, std::fabs(c.a0)) + 1.0 / kA) << "case target " << c.target;
    EXPECT_LE(r.j_peak, c.j_max + 1.0 / kJ) << "case target " << c.target;
    // The final speed is the target (slope resolution 2^-32 rad/s per period; a few LSB).
    EXPECT_LE(std::abs(r.last.omega_Q16_radps - target), 3) << "case target " << c.target;
    EXPECT_EQ(r.last.domega_Q12_radps2, 0);
    EXPECT_EQ(r.last.d2omega_Q8_radps3, 0);
    // continuity along the plan (starts at the given speed, no jumps)
    RefCursor cur;
    EXPECT_LE(std::abs(ref_eval(plan.profile(), 1000, cur).omega_Q16_radps - start.omega_Q16_radps), 1);
    expect_continuous(plan.profile(), r.n_hold + 10, std::max(c.a_max, std::fabs(c.a0)), c.j_max,
                      2 * c.j_max / kTs /* 6|da|/Tb^2 <= 4 j/Tb, Tb >= 2 Ts */);
  }
}

// A retarget while accelerating towards the target keeps accelerating: the acceleration never
// falls back to zero on the way (the planner used to blend to zero first, every time).
TEST(Reference, SpeedCommandFromThePresentAccelerationDoesNotDip) {
  RefPlan plan{};
  const RefLimits lim{1000 * 4096, 100000 * 256};
  const RefSample start{20 * 65536, 600 * 4096, 0};
  ASSERT_EQ(plan_speed_command(start, 500, 120 * 65536, lim, kF, plan), PlanStatus::kOk);
  RefCursor c;
  const RefProfile p = plan.profile();
  double a_min = 1e9;
  RefSample s{};
  for (std::uint32_t n = 500; n < 500 + 2000; ++n) {  // the first 0.1 s: well before the arrival
    s = ref_eval(p, n, c);
    a_min = std::min(a_min, s.domega_Q12_radps2 / kA);
  }
  EXPECT_GE(a_min, 600 - 1.0 / kA) << "the acceleration dipped below the present 600 rad/s^2";
  EXPECT_EQ(ref_eval(p, 500, c).domega_Q12_radps2, start.domega_Q12_radps2) << "starts at the present acceleration";
}

TEST(Reference, SpeedCommandLongMoveReachesAMax) {
  RefPlan plan{};
  const RefLimits lim{500 * 4096, 20000 * 256};
  ASSERT_EQ(plan_speed_command(RefSample{0, 0, 0}, 0, 100 * 65536, lim, kF, plan), PlanStatus::kOk);
  const PlanRun r = run_plan(plan, 0);
  EXPECT_GT(r.a_peak, 0.99 * 500);  // trapezoid: the peak is a_max up to the duration rounding
  EXPECT_GT(r.j_peak, 0.99 * 20000);
  // duration ~ D/a + 1.5 a/j = 0.2 + 0.0375 s
  EXPECT_NEAR(r.n_hold * kTs, 0.2375, 2 * kTs);
}

TEST(Reference, SpeedCommandRejectsBadLimits) {
  RefPlan plan{};
  EXPECT_EQ(plan_speed_command(RefSample{0, 0, 0}, 0, 65536, RefLimits{0, 256}, kF, plan), PlanStatus::kBadLimits);
  EXPECT_EQ(plan_speed_command(RefSample{0, 0, 0}, 0, 65536, RefLimits{4096, -1}, kF, plan), PlanStatus::kBadLimits);
  EXPECT_EQ(plan_speed_command(RefSample{0, 0, 0}, 0, 65536, RefLimits{4096, 256}, 0, plan), PlanStatus::kBadLimits);
}

// Long ramps (a small acceleration limit, a large target): the plan either reaches the target or
// is refused; no intermediate (durations, period counts, slopes) is truncated to 32 bits.
TEST(Reference, SpeedCommandLongRampReachesTheTargetOrIsRefused) {
  int planned = 0, refused = 0;
  for (std::int32_t a_max : {1, 40, 410, 4096, 1000 * 4096}) {         // 2.4e-4 .. 1000 rad/s^2
    for (std::int32_t j_max : {1, 256, 100000 * 256}) {                 // 3.9e-3 .. 1e5 rad/s^3
      for (double target : {51.0, 1000.0, 30000.0, -32000.0}) {
        for (std::uint32_t n0 : {0U, 4000000000U}) {
          RefPlan plan{};
          const std::int32_t t = static_cast<std::int32_t>(std::lround(target * kW));
          const PlanStatus st = plan_speed_command(RefSample{0, 0, 0}, n0, t, RefLimits{a_max, j_max}, kF, plan);
          if (st != PlanStatus::kOk) {
            EXPECT_EQ(st, PlanStatus::kOutOfRange);
            ++refused;
            continue;
          }
          ++planned;
          const RefProfile p = plan.profile();
          for (std::uint16_t i = 1; i < p.count; ++i)
            ASSERT_GT(p.seg[i].n_start, p.seg[i - 1].n_start) << "period counter wrapped: a_max " << a_max << " j " << j_max;
          RefCursor c;
          const RefSample end = ref_eval(p, p.seg[p.count - 1].n_start + 10U, c);
          EXPECT_LE(std::abs(end.omega_Q16_radps - t), 3 + std::abs(t) / (1 << 30))
              << "accepted, but holds at " << end.omega_Q16_radps / kW << " rad/s instead of " << target
              << " (a_max " << a_max / kA << " rad/s^2, j_max " << j_max / kJ << " rad/s^3, n0 " << n0 << ")";
        }
      }
    }
  }
  EXPECT_GT(planned, 0);
  EXPECT_GT(refused, 0) << "some of these cannot fit the 32-bit period counter";
}

}  // namespace
