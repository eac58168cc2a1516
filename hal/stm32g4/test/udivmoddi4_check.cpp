// Check of the images' __udivmoddi4 (src/udivmoddi4.cpp) on an emulated Cortex-M4 (QEMU
// mps2-an386, the test image start-up of tests/target): ctest stm32.udivmoddi4 (label target).
// Test code, target only.
//
// Oracle independent of any division routine: the quotient and remainder of n / d (d != 0) are
// the unique q, r with q d + r = n and r < d; q d is formed exactly in 128 bits from 32 x 32
// products. Also through the compiler's operators ('/' and '%' on uint64 and int64 call
// __aeabi_uldivmod / __aeabi_ldivmod, which call the routine under test): C's truncation toward
// zero, checked on the magnitudes. Inputs: edge values and their neighbours, every pair of
// operand bit lengths 1..64 (random operands), and random pairs (xorshift64, fixed seed).
// Exit 0: all exact; 1: a mismatch (the first ones are printed with their operands).
// "selftest" on the command line: the oracle must reject a wrong quotient (exit 1 expected).
#include <cstdint>
#include <initializer_list>

#include "golden_check.h"
#include "semihosting.h"

extern "C" std::uint64_t __udivmoddi4(std::uint64_t n, std::uint64_t d, std::uint64_t* rem);

namespace {

std::uint64_t g_state = 0x9E3779B97F4A7C15ULL;
std::uint64_t rnd() {
  g_state ^= g_state << 13U;
  g_state ^= g_state >> 7U;
  g_state ^= g_state << 17U;
  return g_state;
}
std::uint64_t rnd_bits(unsigned b) { return b >= 64U ? rnd() : rnd() & ((std::uint64_t{1} << b) - 1U); }

// q d + r == n exactly (no wrap: the 128-bit sum has a zero high half) and r < d.
bool exact(std::uint64_t n, std::uint64_t d, std::uint64_t q, std::uint64_t r) {
  if (r >= d) return false;
  const std::uint64_t q0 = q & 0xFFFFFFFFU, q1 = q >> 32U, d0 = d & 0xFFFFFFFFU, d1 = d >> 32U;
  const std::uint64_t p00 = q0 * d0, p01 = q0 * d1, p10 = q1 * d0, p11 = q1 * d1;
  const std::uint64_t mid = (p00 >> 32U) + (p01 & 0xFFFFFFFFU) + (p10 & 0xFFFFFFFFU);  // < 3 * 2^32
  std::uint64_t lo = (p00 & 0xFFFFFFFFU) | (mid << 32U);
  std::uint64_t hi = p11 + (p01 >> 32U) + (p10 >> 32U) + (mid >> 32U);
  const std::uint64_t sum = lo + r;
  hi += sum < lo ? 1U : 0U;
  lo = sum;
  return hi == 0U && lo == n;
}

std::uint32_t g_cases = 0U, g_fails = 0U;
bool g_selftest = false;
volatile std::uint64_t g_vn, g_vd;  // keep the operators from being folded
volatile std::int64_t g_va, g_vb;

void fail(std::uint64_t n, std::uint64_t d, const char* what) {
  if (g_fails++ < 8U) {
    hinf::semi::write0(hinf::golden::Line().str("MISMATCH ").str(what).str(" n=").hex64(n).str(" d=").hex64(d).str("\n").c_str());
  }
}

void check(std::uint64_t n, std::uint64_t d) {
  if (d == 0U) return;
  ++g_cases;
  std::uint64_t r = 0U;
  std::uint64_t q = __udivmoddi4(n, d, &r);
  if (g_selftest && n > d) ++q;  // a wrong quotient the oracle must see
  if (!exact(n, d, q, r)) return fail(n, d, "__udivmoddi4");
  if (g_selftest) return;
  if (__udivmoddi4(n, d, nullptr) != q) return fail(n, d, "__udivmoddi4 (no remainder)");
  g_vn = n;
  g_vd = d;
  if (g_vn / g_vd != q) return fail(n, d, "uint64 /");
  if (g_vn % g_vd != r) return fail(n, d, "uint64 %");
  const auto a = static_cast<std::int64_t>(n), b = static_cast<std::int64_t>(d);
  if (a == INT64_MIN && b == -1) return;  // overflows (undefined in C)
  const std::uint64_t ua = a < 0 ? 0U - n : n, ub = b < 0 ? 0U - d : d;
  std::uint64_t ur = 0U;
  const std::uint64_t uq = __udivmoddi4(ua, ub, &ur);
  if (!exact(ua, ub, uq, ur)) return fail(n, d, "__udivmoddi4 (magnitudes)");
  g_va = a;
  g_vb = b;
  const std::uint64_t want_q = (a < 0) != (b < 0) ? 0U - uq : uq, want_r = a < 0 ? 0U - ur : ur;
  if (static_cast<std::uint64_t>(g_va / g_vb) != want_q) return fail(n, d, "int64 /");
  if (static_cast<std::uint64_t>(g_va % g_vb) != want_r) return fail(n, d, "int64 %");
}

}  // namespace

int main() {
  // the command line is "<image path> [selftest]" (a path too long for the buffer: no self-test,
  // and stm32.udivmoddi4_selftest fails visibly)
  char cmdline[512] = {};
  if (hinf::semi::get_cmdline(cmdline, sizeof cmdline)) {
    const char* p = cmdline;
    while (*p != '\0' && *p != ' ') ++p;  // the image path
    while (*p == ' ') ++p;
    const char* want = "selftest";
    while (*want != '\0' && *p == *want) ++p, ++want;
    g_selftest = *want == '\0' && (*p == '\0' || *p == ' ');
  }
  const std::uint64_t edge[] = {0U, 1U, 2U, 3U, 7U, 10U, 1000U, 0x7FFFFFFFU, 0x80000000U, 0xFFFFFFFFU, 0x100000000ULL,
                                1000000000000ULL, 0x7FFFFFFFFFFFFFFFULL, 0x8000000000000000ULL, 0xFFFFFFFF00000000ULL,
                                0xFFFFFFFFFFFFFFFFULL};
  for (const std::uint64_t n : edge) {
    for (const std::uint64_t d : edge) {
      for (const std::uint64_t dn : {0ULL, 1ULL, ~0ULL}) {
        for (const std::uint64_t dd : {0ULL, 1ULL, ~0ULL}) check(n + dn, d + dd);
      }
    }
  }
  for (unsigned bn = 1U; bn <= 64U; ++bn) {
    for (unsigned bd = 1U; bd <= 64U; ++bd) {
      for (int k = 0; k < 16; ++k) {
        const std::uint64_t n = rnd_bits(bn), d = rnd_bits(bd);
        check(n, d);
        check(n, n - (d & 7U));  // quotients 0, 1 and just above
      }
    }
  }
  for (int k = 0; k < 200000; ++k) check(rnd() >> (rnd() & 63U), rnd() >> (rnd() & 63U));
  hinf::semi::write0(hinf::golden::Line().str(g_fails == 0U ? "UDIVMODDI4 OK" : "UDIVMODDI4 FAILED").str(": ").dec(g_cases)
                         .str(" divisions, ").dec(g_fails).str(" wrong\n").c_str());
  return g_fails == 0U ? 0 : 1;
}
