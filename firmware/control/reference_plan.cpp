// Speed-command planner (see reference.h): MAIN LOOP ONLY. Its own file so the MCU build can
// compile it for size (firmware/CMakeLists.txt) while ref_eval (ISR) keeps -O3.
#include "control/reference.h"

#include "fixed/angle.h"
#include "fixed/q.h"

namespace hinf::ctl {
namespace {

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
PlanStatus plan_speed_command(RefSample start, std::uint32_t n_start, std::int32_t target_Q16_radps, RefLimits lim,
                              std::uint32_t f_pwm, RefPlan& out) {
  out.count = 0U;
  if (lim.a_max_Q12_radps2 <= 0 || lim.j_max_Q8_radps3 <= 0 || f_pwm == 0U) return PlanStatus::kBadLimits;
  const std::int64_t f = f_pwm;
  const std::int64_t j = lim.j_max_Q8_radps3;
  // Blend length for an acceleration change |da| (Q12) at jerk <= j (Q8): peak jerk of the
  // smoothstep blend is 1.5 |da| / T_b, so Nb = ceil(1.5 |da| 2^-12 f / (j 2^-8)) = ceil(3 |da| f / (32 j)),
  // rounded up to at least 2 periods.
  auto blend_len = [&](std::int64_t da_abs) -> std::int64_t {
    const std::int64_t num = 3 * da_abs * f, den = 32 * j;
    const std::int64_t nb = (num + den - 1) / den;
    return nb < 2 ? 2 : nb;
  };
  std::uint32_t n = n_start;
  std::int32_t w = start.omega_Q16_radps;
  std::int32_t a = start.domega_Q12_radps2;
  auto push = [&](std::uint32_t len, std::int32_t a0, std::int32_t inc, std::int32_t da) {
    out.seg[out.count++] = make_segment(n, len, w, a0, inc, da, f_pwm);
  };
  // Phase 0: bring the acceleration to zero.
  if (a != 0) {
    const std::int64_t a_abs = a < 0 ? -std::int64_t{a} : a;
    const std::int64_t nb = blend_len(a_abs);
    if (nb > 65535) return PlanStatus::kOutOfRange;
    const std::int32_t inc = sat_i32(div_round(std::int64_t{a} * 1048576, f));  // a Ts 2^32 = a 2^-12 2^32 / f
    push(static_cast<std::uint32_t>(nb), a, inc, -a);
    w = omega_after(out.seg[out.count - 1U], static_cast<std::uint32_t>(nb));
    n += static_cast<std::uint32_t>(nb);
    a = 0;
  }
  const std::int64_t d = std::int64_t{target_Q16_radps} - w;
  if (d != 0) {
    const std::int64_t sigma = d < 0 ? -1 : 1;
    const auto d_abs = static_cast<std::uint64_t>(d < 0 ? -d : d);  // Q16, < 2^32
    const auto amax = static_cast<std::uint64_t>(lim.a_max_Q12_radps2);
    // Peak acceleration: a_max if the move is long enough (D >= 1.5 a_max^2 / j in the formats:
    // D j >= 1.5 a^2), else sqrt(D j / 1.5) (Q12: a^2 in Q24 = D * j / 1.5). uint64 products < 2^64.
    std::uint64_t ap = amax;
    if (d_abs * static_cast<std::uint64_t>(j) < amax * amax + (amax * amax) / 2U) {
      ap = fx::isqrt64(d_abs * static_cast<std::uint64_t>(j) * 2U / 3U);
      if (ap < 1U) ap = 1U;
    }
    const std::int64_t n1 = blend_len(static_cast<std::int64_t>(ap));
    if (n1 > 65535) return PlanStatus::kOutOfRange;
    // Linear part: D / ap - 1.5 ap / j seconds, in periods, rounded up (ceil(x) - floor(y) >= x - y).
    const std::int64_t x_ceil = (static_cast<std::int64_t>(d_abs) * f + 16 * static_cast<std::int64_t>(ap) - 1) /
                                (16 * static_cast<std::int64_t>(ap));
    const std::int64_t y_floor = (3 * static_cast<std::int64_t>(ap) * f) / (32 * j);
    std::int64_t nlin = x_ceil - y_floor;
    if (nlin < 0) nlin = 0;
    // Exact slope from the rounded durations: D = inc * (N1 + Nlin) (the two blends contribute
    // ap * T_b / 2 each). inc in 2^-32 rad/s per period must fit int32.
    const std::int64_t m = n1 + nlin;
    const std::int64_t inc64 = div_round(static_cast<std::int64_t>(d_abs) * 65536, m);
    if (inc64 > 2147483647) return PlanStatus::kOutOfRange;
    const auto inc = static_cast<std::int32_t>(sigma * inc64);
    const auto ap_q12 = sat_i32(div_round(std::int64_t{inc} * f, std::int64_t{1} << 20));
    push(static_cast<std::uint32_t>(n1), 0, 0, ap_q12);  // blend up
    w = omega_after(out.seg[out.count - 1U], static_cast<std::uint32_t>(n1));
    n += static_cast<std::uint32_t>(n1);
    if (nlin > 0) {
      push(0U, ap_q12, inc, 0);
      w = omega_after(out.seg[out.count - 1U], static_cast<std::uint32_t>(nlin));
      n += static_cast<std::uint32_t>(nlin);
    }
    push(static_cast<std::uint32_t>(n1), ap_q12, inc, -ap_q12);  // blend down
    w = omega_after(out.seg[out.count - 1U], static_cast<std::uint32_t>(n1));
    n += static_cast<std::uint32_t>(n1);
  }
  push(0U, 0, 0, 0);  // hold at the reached speed
  (void)a;
  return PlanStatus::kOk;
}

}  // namespace hinf::ctl
