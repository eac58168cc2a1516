// Decimal numbers of the console (decimal.h). MAIN LOOP only.
#include "app/decimal.h"

namespace hinf::app {

// Parses [+-]digits[.digits][(e|E)[+-]digits]; false on anything else. Keeps 18 digits.
bool parse_dec(const char* t, Dec& d) {
  d = Dec{};
  if (*t == '+' || *t == '-') d.neg = *t++ == '-';
  int digits = 0, sig = 0;
  bool dot = false;
  for (; *t && *t != 'e' && *t != 'E'; ++t) {
    if (*t == '.') {
      if (dot) return false;
      dot = true;
      continue;
    }
    if (*t < '0' || *t > '9') return false;
    ++digits;
    if (sig < 18) {
      d.mant = d.mant * 10 + (*t - '0');
      if (d.mant) ++sig;
      if (dot) --d.exp;
    } else if (!dot) {
      ++d.exp;  // digits beyond 18 before the point scale the value
    }
  }
  if (!digits) return false;
  if (*t == 'e' || *t == 'E') {
    ++t;
    bool eneg = false;
    if (*t == '+' || *t == '-') eneg = *t++ == '-';
    int e = 0, ed = 0;
    for (; *t; ++t) {
      if (*t < '0' || *t > '9' || e > 999) return false;
      e = e * 10 + (*t - '0');
      ++ed;
    }
    if (!ed) return false;
    d.exp += eneg ? -e : e;
  }
  return true;
}
// round(value * 2^frac_bits) into out, |out| <= max_abs; false if out of range.
bool to_fixed(Dec d, unsigned frac_bits, std::int64_t max_abs, std::int64_t& out) {
  std::int64_t m = d.mant;
  int e = d.exp;
  const std::int64_t lim = (std::int64_t{1} << (62 - frac_bits));
  while (m >= lim) {  // keep m * 2^frac_bits in int64
    m = (m + 5) / 10;
    ++e;
  }
  std::int64_t v = m << frac_bits;
  for (; e > 0; --e) {
    if (v > max_abs) return false;
    v *= 10;
  }
  for (; e < 0 && v; ++e) v = (v + 5) / 10;
  if (v > max_abs) return false;
  out = d.neg ? -v : v;
  return true;
}
bool to_scaled(Dec d, unsigned decimals, std::int32_t min, std::int32_t max, std::int32_t& out) {
  std::int64_t m = d.mant;
  int e = d.exp + static_cast<int>(decimals);
  for (; e < 0 && m != 0; ++e) m = e == -1 ? (m + 5) / 10 : m / 10;  // rounds once, at the last digit
  for (; e > 0; --e) {
    if (m > 4000000000LL) return false;
    m *= 10;
  }
  if (m > 4000000000LL) return false;
  const std::int64_t v = d.neg ? -m : m;
  if (v < min || v > max) return false;
  out = static_cast<std::int32_t>(v);
  return true;
}

TextLine& put_scaled(TextLine& l, std::int32_t v, unsigned decimals) {
  std::int64_t p = 1;
  for (unsigned k = 0; k < decimals; ++k) p *= 10;
  const std::int64_t a = v < 0 ? -std::int64_t{v} : std::int64_t{v};
  if (v < 0) l.s("-");
  l.i(a / p);
  if (decimals == 0U) return l;
  l.s(".");
  for (std::int64_t q = p / 10; q > 0; q /= 10) l.i((a / q) % 10);
  return l;
}

}  // namespace hinf::app
