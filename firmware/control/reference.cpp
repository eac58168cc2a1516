// Speed reference generator (see reference.h for the formats and the blend).
#include "control/reference.h"

#include "fixed/angle.h"
#include "fixed/q.h"

namespace hinf::ctl {
namespace {

// Blend polynomials at s = x / 2^31 for ANY int32 x (x < 0 only from a segment table that breaks
// the contract: a blend evaluated at k >= Nb); Q1.31 products rounded to nearest, int64 sums.
// The reference the fast path of ref_eval must equal bit for bit. Out of line: never on the
// ISR path of a valid table. CALLED IN INTERRUPT CONTEXT.
// Returns the blend's omega term (2^-32 rad/s), domega and d2omega.
struct BlendTerms {
  std::int64_t om;
  std::int32_t domega_Q12_radps2;
  std::int32_t d2omega_Q8_radps3;
};
[[gnu::noinline]] BlendTerms blend_general(const RefSegment& s, std::int32_t x) {
  auto mh = [](std::int32_t a, std::int32_t b) {
    return static_cast<std::int32_t>((std::int64_t{a} * b + (std::int64_t{1} << 30)) >> 31);
  };
  // (the int32 differences wrap, through uint32: for x < 0 they can overflow, which was
  // undefined behaviour in the int32 form; for x >= 0 they cannot)
  auto sub_wrap = [](std::int32_t a, std::int32_t b) {
    return static_cast<std::int32_t>(static_cast<std::uint32_t>(a) - static_cast<std::uint32_t>(b));
  };
  const std::int32_t x2 = mh(x, x), x3 = mh(x2, x), x4 = mh(x2, x2);
  const std::int32_t p_om = sub_wrap(x3, x4 >> 1);
  const std::int64_t p_a64 = 3 * std::int64_t{x2} - 2 * std::int64_t{x3};
  const auto p_a = static_cast<std::int32_t>(p_a64 > fx::kQ31Max ? fx::kQ31Max : p_a64);
  const std::int32_t p_j = sub_wrap(x, x2);
  return BlendTerms{(std::int64_t{s.b_Q16_radps} * p_om + (std::int64_t{1} << 14)) >> 15,
                    fx::sat_q31(std::int64_t{s.a0_Q12_radps2} +
                                ((std::int64_t{s.da_Q12_radps2} * p_a + (std::int64_t{1} << 30)) >> 31)),
                    static_cast<std::int32_t>((std::int64_t{s.jc6_Q8_radps3} * p_j + (std::int64_t{1} << 30)) >> 31)};
}

// round(a b / 2^31) for 0 <= a, b < 2^31 as the high word of (2a) b + 2^31 (2a < 2^32: one
// UMLAL); result in [0, 2^31 - 1]. Exact (= blend_general's mh).
inline std::int32_t mh_pos(std::uint32_t a2, std::int32_t b) {
  return static_cast<std::int32_t>((std::uint64_t{a2} * static_cast<std::uint32_t>(b) + (std::uint64_t{1} << 31U)) >> 32U);
}

}  // namespace

// CALLED IN INTERRUPT CONTEXT.
// Q formats: omega Q15.16, domega Q19.12, d2omega Q23.8 (reference.h); s Q1.31 in [0, 1).
// Rounding: to nearest (ties up) once per product. Overflow: saturates each output to int32;
// the intermediate inc * k is exact in int64 (|inc| < 2^31, k < 2^32).
// Fast path of a blend (s = x / 2^31 with x >= 0, every valid table): the same products with
// every operand in [0, 2^31), so each rounding is a high word (UMLAL/SMLAL) and the sums fit
// 32 bits; bit-identical to blend_general (every x >= 0 compared once off-line; a dense sample
// and random segments in tests/unit/reference_test.cpp, BlendFastPathBitIdenticalToInt64Form).
RefSample ref_eval(const RefProfile& p, std::uint32_t n, RefCursor& cursor) {
  const RefSegment* const seg = p.seg;
  const std::uint32_t count = p.count;
  std::uint32_t i = cursor.index;
  if (i >= count || n < seg[i].n_start) i = 0U;
  const RefSegment* sp = seg + i;
  for (; i + 1U < count && sp[1].n_start <= n; ++i) ++sp;
  cursor.index = static_cast<std::uint16_t>(i);
  const RefSegment& s = *sp;
  // before the first segment: its start value (k = 0); branch-free (a branch here costs GCC a
  // 64-bit k in both products)
  const std::uint32_t k = (n - s.n_start) & (0U - static_cast<std::uint32_t>(n >= s.n_start));
  // k clamped to 2^31 - 1 (29.8 h at 20 kHz) so inc * k is a signed 32x32 -> 64 product; only a
  // final hold (inc == 0) can last that long.
  // (fx::pin32: a signed 32 x 32 multiply; the compiler's knowledge that k31 >= 0 otherwise turns
  // the product into an unsigned multiply with a sign correction)
  const std::uint32_t k31 = k < 0x7FFFFFFFU ? k : 0x7FFFFFFFU;
  std::int64_t om = std::int64_t{s.omega0_Q16_radps} * 65536 +
                    std::int64_t{s.inc_Q32_radps} * fx::pin32(static_cast<std::int32_t>(k31));
  std::int32_t domega = s.a0_Q12_radps2;
  std::int32_t d2omega = 0;
  if (s.len_periods > 0U) {
    // s in Q1.31 = round(k * round(2^52 / Nb) / 2^21): k < Nb < 2^16, so the product is < 2^53 and
    // s <= 2^31 - 2^31/Nb + 1 < 2^31 (no wrap); its error is < 2^-31 + k 2^-53 (negligible).
    const auto x = static_cast<std::int32_t>((k * s.s_step_q52 + (std::uint64_t{1} << 20U)) >> 21U);
    if (x >= 0) {
      // Powers of s in [0, 1): x2 <= x, x3 <= x2, x4 <= x2, all in [0, 2^31).
      const std::uint32_t x_2 = static_cast<std::uint32_t>(x) * 2U;
      const std::int32_t x2 = mh_pos(x_2, x);
      const std::int32_t x3 = mh_pos(x_2, x2);
      const std::int32_t x4 = mh_pos(static_cast<std::uint32_t>(x2) * 2U, x2);
      const std::int32_t p_om = x3 - (x4 >> 1);  // s^3 - s^4/2, [0, 1/2]
      // smoothstep 3 s^2 - 2 s^3 = x2 + 2 (x2 - x3) in [0, 2^31 + 2] (< 2^32: exact in uint32)
      const std::uint32_t p_a_u = static_cast<std::uint32_t>(x2) * 3U - static_cast<std::uint32_t>(x3) * 2U;
      const std::int32_t p_a = fx::pin32(p_a_u > 0x7FFFFFFFU ? fx::kQ31Max : static_cast<std::int32_t>(p_a_u));
      const std::int32_t p_j2 = 2 * (x - x2);  // 2 (s - s^2), [0, 2^30]
      om += (std::int64_t{s.b_Q16_radps} * p_om + (std::int64_t{1} << 14)) >> 15;  // Q16*Q31 -> 2^-32
      // |da * p_a / 2^31| < 2^31: the rounded quotient fits int32 (low 32 bits of the shift)
      const auto dp = static_cast<std::int32_t>(static_cast<std::uint32_t>(
          static_cast<std::uint64_t>(std::int64_t{s.da_Q12_radps2} * p_a + (std::int64_t{1} << 30)) >> 31U));
      domega = fx::add_sat(s.a0_Q12_radps2, dp);
      // |jc6 * p_j / 2^31| <= |jc6| / 4: cannot overflow; round(jc6 p_j / 2^31) = hi(jc6 2p_j + 2^31)
      d2omega = static_cast<std::int32_t>(static_cast<std::uint32_t>(
          static_cast<std::uint64_t>(std::int64_t{s.jc6_Q8_radps3} * p_j2 + (std::int64_t{1} << 31)) >> 32U));
    } else {
      const BlendTerms b = blend_general(s, x);
      om += b.om;
      domega = b.domega_Q12_radps2;
      d2omega = b.d2omega_Q8_radps3;
    }
  }
  return RefSample{fx::acc_to_q31(om, 16U), domega, d2omega};
}

// CALLED IN INTERRUPT CONTEXT. Q8.24 scale; rounds to nearest (ties up); saturates.
RefSample ref_scale(RefSample r, std::int32_t scale_Q24) {
  return RefSample{fx::acc_to_q31(std::int64_t{r.omega_Q16_radps} * scale_Q24, 24U),
                   fx::acc_to_q31(std::int64_t{r.domega_Q12_radps2} * scale_Q24, 24U),
                   fx::acc_to_q31(std::int64_t{r.d2omega_Q8_radps3} * scale_Q24, 24U)};
}

}  // namespace hinf::ctl
