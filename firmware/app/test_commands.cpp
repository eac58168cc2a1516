// Test-only console commands (test_commands.h), linked into host and test builds only
// (HINF_TEST_COMMANDS=ON). MAIN LOOP only.
//   inject table_bitflip <w> <b>   flip bit b (0..31) of header word w (0..3) of the RAM copy of
//                                  the gain-table header the boot check verifies; only in the
//                                  command batch before the boot check (app/protect.h)
#include "app/test_commands.h"

#include <cstdint>

#include "app/protect.h"
#include "app/text_line.h"

namespace hinf::app {
namespace {

bool eq(const char* a, const char* b) {
  while (*a && *a == *b) ++a, ++b;
  return *a == *b;
}
// Decimal digits only, <= max; false on anything else.
bool parse_small(const char* t, std::uint32_t max, std::uint8_t& out) {
  if (!t || !*t) return false;
  std::uint32_t v = 0U;
  for (; *t; ++t) {
    if (*t < '0' || *t > '9') return false;
    v = v * 10U + static_cast<std::uint32_t>(*t - '0');
    if (v > max) return false;
  }
  out = static_cast<std::uint8_t>(v);
  return true;
}

}  // namespace

[[gnu::cold]] bool test_command(char* const* tok, int nt) {
  if (!eq(tok[0], "inject")) return false;
  std::uint8_t w = 0U, b = 0U;
  if (nt != 4 || !eq(tok[1], "table_bitflip") || !parse_small(tok[2], 3U, w) || !parse_small(tok[3], 31U, b)) {
    TextLine::say("err inject: expected 'inject table_bitflip <header word 0..3> <bit 0..31>'");
  } else if (!protect_inject_table_bitflip(w, b)) {
    TextLine::say("err inject: the boot check already ran (send it before the first interrupt)");
  } else {
    TextLine().s("ok inject table_bitflip ").i(w).s(" ").i(b).send();
  }
  return true;
}

}  // namespace hinf::app
