// Decimal numbers of the console (no floating point): parsing to an exact decimal, conversion to
// fixed point or to an integer count of 10^-decimals units, and printing such a count. MAIN LOOP.
#pragma once

#include <cstdint>

#include "app/text_line.h"

namespace hinf::app {

// A decimal number: value = mant * 10^exp (mant >= 0 with sign separate).
struct Dec {
  std::int64_t mant = 0;
  int exp = 0;
  bool neg = false;
};
// Parses [+-]digits[.digits][(e|E)[+-]digits]; false on anything else. Keeps 18 digits.
bool parse_dec(const char* t, Dec& d);
// round(value * 2^frac_bits) into out, |out| <= max_abs; false if out of range.
bool to_fixed(Dec d, unsigned frac_bits, std::int64_t max_abs, std::int64_t& out);
// round(value * 10^decimals) (half away from zero) into out, min <= out <= max; false otherwise.
bool to_scaled(Dec d, unsigned decimals, std::int32_t min, std::int32_t max, std::int32_t& out);
// Appends v / 10^decimals with exactly `decimals` digits after the point ("-1.250").
TextLine& put_scaled(TextLine& l, std::int32_t v, unsigned decimals);

}  // namespace hinf::app
