// Speed-command planner (see reference.h): MAIN LOOP ONLY. Its own file so the MCU build can
// compile it for size (firmware/CMakeLists.txt) while ref_eval (ISR) keeps -O3.
#include "control/reference.h"

#include "fixed/angle.h"
#include "fixed/q.h"

namespace hinf::ctl {
namespace {

// div_round (reference.h) out of line: called a dozen times here, one copy of the 64-bit
// division sequence instead of one per call (main loop only; same result).
[[gnu::noinline]] std::int64_t divr(std::int64_t num, std::int64_t den) { return div_round(num, den); }

// Exact end state of a segment at k = len (blend) or k = len_linear (linear), as the evaluator
// would produce it in the limit: omega0 + inc k / 2^16 + B / 2 (the blend polynomial is 1/2 at
// s = 1). Rounds to nearest. Main loop only.
std::int32_t omega_after(const RefSegment& s, std::uint32_t k) {
  std::int64_t om = std::int64_t{s.omega0_Q16_radps} * 65536 + std::int64_t{s.inc_Q32_radps} * k;
  if (s.len_periods > 0U) om += std::int64_t{s.b_Q16_radps} * 32768;  // B/2 in 2^-32 units
  return sat_i32(fx::rshift_round(om, 16U));
}

}  // namespace

// MAIN LOOP ONLY. Integer math (int64/uint64 with divisions, isqrt64); see reference.h.
// Overflow: every product is bounded in its comment; every period count is checked against the
// 32-bit period counter (the plan ends before 2^32 - 1) and the evaluator's 2^31 - 1 periods per
// segment, and the reached speed against the target: anything else is refused (kOutOfRange).
PlanStatus plan_speed_command(RefSample start, std::uint32_t n_start, std::int32_t target_Q16_radps, RefLimits lim,
                              std::uint32_t f_pwm, RefPlan& out) {
  out.count = 0U;
  if (lim.a_max_Q12_radps2 <= 0 || lim.j_max_Q8_radps3 <= 0 || f_pwm == 0U || f_pwm > kPlanMaxPwmHz) return PlanStatus::kBadLimits;
  const std::int64_t f = f_pwm;
  const std::int64_t j = lim.j_max_Q8_radps3;
  // Blend length for an acceleration change |da| (Q12, < 2^32) at jerk <= j (Q8): peak jerk of the
  // smoothstep blend is 1.5 |da| / T_b, so Nb = ceil(1.5 |da| 2^-12 f / (j 2^-8)) = ceil(3 |da| f / (32 j)),
  // rounded up to at least 2 periods (3 |da| f < 2^32 * 3 * 2^20: no overflow).
  auto blend_len = [&](std::int64_t da_abs) -> std::int64_t {
    const std::int64_t num = 3 * da_abs * f, den = 32 * j;
    const std::int64_t nb = (num + den - 1) / den;
    return nb < 2 ? 2 : nb;
  };
  std::uint32_t n = n_start;
  std::int64_t elapsed = 0;  // periods planned so far (checked against the counter's range)
  std::int32_t w = start.omega_Q16_radps;
  std::int32_t a = start.domega_Q12_radps2;
  auto push = [&](std::uint32_t len, std::int32_t a0, std::int32_t inc, std::int32_t da) {
    out.seg[out.count++] = make_segment(n, len, w, a0, inc, da, f_pwm);
  };
  // Advances the plan's clock by len periods; false if the plan would pass the 32-bit counter.
  auto advance = [&](std::int64_t len) {
    elapsed += len;
    if (len > kPlanMaxSegmentPeriods || std::int64_t{n_start} + elapsed > kPlanLastPeriod) return false;
    n = static_cast<std::uint32_t>(std::int64_t{n_start} + elapsed);
    return true;
  };
  const auto amax = static_cast<std::uint64_t>(lim.a_max_Q12_radps2);
  // From the present acceleration straight to the peak towards the target, unless that
  // overshoots (a_n > a_max, or a_n > 0 and the stop from a_n lies beyond the target: blending
  // a_n to 0 covers a_n T(a_n) / 2, T(a_n) = blend_len(a_n) / f, in Q16 a_n Nb 16 / (2 f)); then
  // first a blend to zero acceleration and the move from rest.
  {
    const std::int64_t d0 = std::int64_t{target_Q16_radps} - w;
    const std::int64_t a_n = (d0 < 0 ? -1 : 1) * std::int64_t{a};  // acceleration towards the target, Q12
    const std::uint64_t d0_abs = static_cast<std::uint64_t>(d0 < 0 ? -d0 : d0);  // Q16, < 2^32
    if (a_n > static_cast<std::int64_t>(amax) ||
        (a_n > 0 && d0_abs * static_cast<std::uint64_t>(2 * f) < static_cast<std::uint64_t>(a_n * blend_len(a_n) * 16))) {
      const std::int64_t a_abs = a < 0 ? -std::int64_t{a} : a;
      const std::int64_t nb = blend_len(a_abs);
      if (nb > 65535) return PlanStatus::kOutOfRange;
      const std::int32_t inc = sat_i32(divr(std::int64_t{a} * 1048576, f));  // a Ts 2^32 = a 2^-12 2^32 / f
      push(static_cast<std::uint32_t>(nb), a, inc, -a);
      w = omega_after(out.seg[out.count - 1U], static_cast<std::uint32_t>(nb));
      if (!advance(nb)) return PlanStatus::kOutOfRange;
      a = 0;
    }
  }
  const std::int64_t d = std::int64_t{target_Q16_radps} - w;
  if (d != 0 || a != 0) {
    const std::int64_t sigma = d < 0 ? -1 : 1;
    const auto d_abs = static_cast<std::uint64_t>(d < 0 ? -d : d);  // Q16, < 2^32
    const std::int64_t a_n = sigma * a;  // here a_n <= a_max, and the target is not overshot
    // Peak acceleration (Q12): a_max if the move is long enough, else without a constant part.
    // From rest: D >= 1.5 a_max^2 / j (in the formats D j >= 1.5 a^2), else ap^2 = D j / 1.5 (Q24).
    // From a_n: D = 0.75 (2 ap^2 - a_n^2) / j, so ap^2 = (2/3) D j + a_n^2 / 2 (D j < 2^63,
    // a_n^2 < 2^62: the sums fit uint64).
    std::uint64_t ap = amax;
    if (a_n == 0) {
      if (d_abs * static_cast<std::uint64_t>(j) < amax * amax + (amax * amax) / 2U) ap = fx::isqrt64(d_abs * static_cast<std::uint64_t>(j) * 2U / 3U);
    } else {
      const std::uint64_t ap2 = d_abs * static_cast<std::uint64_t>(j) / 3U * 2U + static_cast<std::uint64_t>(a_n * a_n) / 2U;
      if (ap2 < amax * amax) ap = fx::isqrt64(ap2);
    }
    if (ap < 1U) ap = 1U;
    const auto api = static_cast<std::int64_t>(ap);
    const std::int64_t n1 = blend_len(api - a_n), n3 = blend_len(api);  // ap >= a_n >= -a_max
    if (n1 > 65535 || n3 > 65535) return PlanStatus::kOutOfRange;
    // Slopes in 2^-32 rad/s per period (int32 fields: |inc| < 2^31, so every inc N < 2^48):
    // inc0 = a_n Ts 2^32 = a_n 2^20 / f; the peak's inc_p from the rounded durations, the blends
    // covering (inc0 + inc_p) N1 / 2 and inc_p N3 / 2:
    //   2 D 2^16 = inc0 N1 + inc_p (N1 + 2 Nlin + N3), Nlin >= 0 the constant part, rounded up.
    // From rest (inc0 = 0, N3 = N1) in the form D = inc (N1 + Nlin).
    const std::int64_t inc0 = divr(a_n * 1048576, f);
    const std::int64_t inc_ap = divr(api * 1048576, f);
    if (a_n != 0 && (inc0 > 2147483647 || inc0 < -2147483647 || inc_ap > 2147483647)) return PlanStatus::kOutOfRange;
    const std::int64_t two_d = 2 * static_cast<std::int64_t>(d_abs) * 65536;  // < 2^49
    std::int64_t nlin = 0;
    if (a_n == 0) {  // D / ap - 1.5 ap / j seconds in periods, rounded up (ceil(x) - floor(y) >= x - y)
      nlin = (static_cast<std::int64_t>(d_abs) * f + 16 * api - 1) / (16 * api) - (3 * api * f) / (32 * j);
    } else if (ap == amax) {  // (2 D 2^16 - inc0 N1) / (2 inc_ap) - (N1 + N3) / 2, rounded up
      const std::int64_t num = two_d - inc0 * n1 - inc_ap * (n1 + n3);
      if (num > 0) nlin = (num + 2 * inc_ap - 1) / (2 * inc_ap);
    }
    if (nlin < 0) nlin = 0;
    if (nlin > kPlanMaxSegmentPeriods) return PlanStatus::kOutOfRange;
    const std::int64_t inc64 =
        a_n == 0 ? divr(static_cast<std::int64_t>(d_abs) * 65536, n1 + nlin) : divr(two_d - inc0 * n1, n1 + 2 * nlin + n3);
    if (inc64 > 2147483647 || inc64 < -2147483647) return PlanStatus::kOutOfRange;
    const auto inc = static_cast<std::int32_t>(sigma * inc64);
    const auto inc0_s = static_cast<std::int32_t>(sigma * inc0);
    const auto ap_q12 = sat_i32(divr(std::int64_t{inc} * f, std::int64_t{1} << 20));
    // From a_n != 0 the two blends differ, so each blend's speed term B (Q16) comes from the slopes
    // it joins (B / 2 = (inc_to - inc_from) N / 2 in 2^-32 rad/s) and the segments chain exactly;
    // from rest the two blends' rounding cancels (the form of make_segment is kept).
    auto blend = [&](std::int64_t len, std::int32_t a0, std::int32_t inc_from, std::int32_t inc_to, std::int32_t da) {
      push(static_cast<std::uint32_t>(len), a0, inc_from, da);
      if (a_n != 0) out.seg[out.count - 1U].b_Q16_radps = sat_i32(divr((std::int64_t{inc_to} - inc_from) * len, 65536));
      w = omega_after(out.seg[out.count - 1U], static_cast<std::uint32_t>(len));
      return advance(len);
    };
    if (!blend(n1, a, inc0_s, inc, ap_q12 - a)) return PlanStatus::kOutOfRange;  // present -> peak
    if (nlin > 0) {
      push(0U, ap_q12, inc, 0);
      w = omega_after(out.seg[out.count - 1U], static_cast<std::uint32_t>(nlin));
      if (!advance(nlin)) return PlanStatus::kOutOfRange;
    }
    if (!blend(n3, ap_q12, inc, 0, -ap_q12)) return PlanStatus::kOutOfRange;  // peak -> 0 at the target
  }
  push(0U, 0, 0, 0);  // hold at the reached speed
  // The speed reached is the target (slope resolution: |target| 2^-31 + a few LSB), or refused.
  const std::int64_t miss = std::int64_t{w} - target_Q16_radps;
  const std::int64_t tol = 4 + (std::int64_t{target_Q16_radps < 0 ? -target_Q16_radps : target_Q16_radps} >> 30);
  if (miss > tol || miss < -tol) {
    out.count = 0U;
    return PlanStatus::kOutOfRange;
  }
  return PlanStatus::kOk;
}

}  // namespace hinf::ctl
