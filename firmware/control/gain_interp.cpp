// Gain-table interpolation (see gain_interp.h).
#include "control/gain_interp.h"

#include "fixed/q.h"

namespace hinf::ctl {

// MAIN LOOP ONLY. Integer: int64 products, one int64 division for t.
std::uint32_t gain_interp(const GainTable& tab, std::int32_t x, std::int32_t* out) {
  const std::uint16_t np = tab.header.grid_points, ne = tab.header.entry_count;
  const std::int32_t* g = tab.grid_mantissa;
  // the end points are held outside the grid: at x = g[0], t = 0; at x = g[np-1], the search
  // ends in the last interval with t = 1 (the products stay exact, see below)
  if (x < g[0]) x = g[0];
  if (x > g[np - 1U]) x = g[np - 1U];
  // binary search: g[lo] <= x <= g[hi], hi = lo + 1 (x < g[hi] unless x = g[np-1])
  std::uint16_t lo = 0U, hi = static_cast<std::uint16_t>(np - 1U);
  while (static_cast<std::uint16_t>(hi - lo) > 1U) {
    const auto mid = static_cast<std::uint16_t>((lo + hi) / 2U);
    if (g[mid] <= x) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  // t in Q1.31, [0, 1]: (x - g_lo) * 2^31 / (g_hi - g_lo); the differences are < 2^32, exact in
  // int64; d * t <= (2^32 - 1) 2^31 < 2^63, and t = 1 gives the end point exactly.
  const std::int64_t span = std::int64_t{g[hi]} - g[lo];
  const std::int64_t t = ((std::int64_t{x} - g[lo]) * 2147483648LL + span / 2) / span;
  const std::uint32_t a = static_cast<std::uint32_t>(lo) * ne, b = a + ne;
  if (tab.mantissa != nullptr) {
    for (std::uint16_t e = 0; e < ne; ++e) {
      const std::int32_t ma = tab.mantissa[a + e];
      const std::int64_t d = std::int64_t{tab.mantissa[b + e]} - ma;  // |d| < 2^32
      out[e] = static_cast<std::int32_t>(ma + fx::rshift_round(d * t, 31U));
    }
    return static_cast<std::uint32_t>(span);
  }
  // int16 offsets from a per-entry base: the base cancels in the difference (|d| < 2^16).
  const std::int16_t* ra = tab.mantissa16 + a;
  const std::int16_t* rb = tab.mantissa16 + b;
  for (std::uint16_t e = 0; e < ne; ++e) {
    const std::int32_t ma = tab.mantissa_base[e] + std::int32_t{ra[e]};
    const std::int64_t d = std::int32_t{rb[e]} - std::int32_t{ra[e]};
    out[e] = static_cast<std::int32_t>(ma + fx::rshift_round(d * t, 31U));
  }
  return static_cast<std::uint32_t>(span);
}

}  // namespace hinf::ctl
