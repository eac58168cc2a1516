// Run-time support of the STM32 images: the unsigned 64-bit division behind libgcc's
// __aeabi_uldivmod / __aeabi_ldivmod (the compiler's calls for int64 '/' and '%'). Those wrappers
// catch the zero divisor and strip the signs, then call __udivmoddi4; an object of the image
// defines it here, so libgcc's generic routine (700 bytes) is not linked: this one is ~10 % of it.
//
// Who divides in 64 bits: main-loop code only (command parsing and replies, the speed-command
// planner, the gain interpolation's fraction, the fault report); no ISR path does (checked on the
// images: nothing reachable from hinf::app::isr_adc_eoc calls __aeabi_*divmod). Speed: a quotient
// of k significant bits takes k shift-subtract steps (about 12 instructions each), a 32-bit
// dividend one UDIV; main loop only, so size wins over speed here.
//
// Exact: unsigned integer division, truncating; the quotient and remainder of n / d are unique
// (q d + r = n, r < d), so the results are those of libgcc's routine for every input.
#include <cstdint>

// n / d, remainder into *rem when rem is not null. d != 0 (the __aeabi_* wrappers never pass 0;
// a zero divisor gives q = 0, r = n here, no trap). Exact, no overflow (q <= n, r < d).
extern "C" std::uint64_t __udivmoddi4(std::uint64_t n, std::uint64_t d, std::uint64_t* rem) {
  std::uint64_t q = 0U;
  if (d != 0U && d <= n) {
    if ((n >> 32U) == 0U) {  // then d < 2^32 too: one hardware division
      const auto n32 = static_cast<std::uint32_t>(n), d32 = static_cast<std::uint32_t>(d);
      q = n32 / d32;
      n = n32 - static_cast<std::uint32_t>(q) * d32;
    } else {
      // long division, one quotient bit per step from the highest that can be set (d shifted up
      // to n's leading bit; the shift keeps d <= n < 2^64)
      int k = __builtin_clzll(d) - __builtin_clzll(n);
      d <<= k;
      for (; k >= 0; --k) {
        q <<= 1U;
        if (n >= d) {
          n -= d;
          q |= 1U;
        }
        d >>= 1U;
      }
    }
  }
  if (rem != nullptr) *rem = n;
  return q;
}
