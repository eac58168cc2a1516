#include "icount_harness.h"

#include <cstdint>

#include "fixed/angle.h"
#include "fixed/q.h"
#include "foc/transforms.h"
#include "golden/golden_vectors.h"
#include "golden_check.h"

using namespace hinf;
using namespace hinf::golden;

// Results go to a volatile sink so no call can be optimised away.
volatile std::uint32_t g_icount_sink;

// The q.h routines are header-inline: each gets an out-of-line wrapper compiled with the same
// flags. noipa keeps GCC from inlining, cloning or specialising them at the call site. Their
// count therefore includes a return instruction that an inlined use does not pay.
extern "C" {
__attribute__((noipa)) void icount_w_empty(std::int32_t, std::int32_t) {}
__attribute__((noipa)) std::int32_t icount_w_mul_q31(std::int32_t a, std::int32_t b) { return fx::mul_q31(a, b); }
__attribute__((noipa)) std::int32_t icount_w_mul_shift(std::int32_t a, std::int32_t b, std::uint32_t s) {
  return fx::mul_shift(a, b, s);
}
__attribute__((noipa)) std::int32_t icount_w_add_sat(std::int32_t a, std::int32_t b) { return fx::add_sat(a, b); }
__attribute__((noipa)) std::int32_t icount_w_sub_sat(std::int32_t a, std::int32_t b) { return fx::sub_sat(a, b); }
}
// Clarke and Park are header-inline too (foc/transforms.h): the same kind of wrapper, with the
// routine's signature, so the count includes the call's struct passing and return like the
// out-of-line routines did before (an inlined use in the ISR pays less).
__attribute__((noipa)) foc::AlphaBeta icount_w_clarke2(fx::q31 a, fx::q31 b) { return foc::clarke2(a, b); }
__attribute__((noipa)) foc::AlphaBeta icount_w_clarke3(fx::q31 a, fx::q31 b, fx::q31 c) { return foc::clarke3(a, b, c); }
__attribute__((noipa)) foc::DQ icount_w_park(foc::AlphaBeta ab, fx::SinCos sc) { return foc::park(ab, sc); }
__attribute__((noipa)) foc::AlphaBeta icount_w_inv_park(foc::DQ dq, fx::SinCos sc) { return foc::inv_park(dq, sc); }

namespace {
template <class T, std::size_t N>
constexpr std::uint32_t count_of(const T (&)[N]) {
  return static_cast<std::uint32_t>(N);
}

std::uint32_t entry_of(const void* fn) {
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(fn)) & ~1U;  // Thumb bit off
}

void report(Printer& out, const char* name, const char* harness, const void* entry, std::uint32_t calls) {
  Line l;
  l.str("ICOUNT ").str(name).str(" harness=").str(harness).str(" entry=").hex32(entry_of(entry));
  l.str(" calls=").dec(calls).str("\n");
  out.write(l.c_str());
}
}  // namespace

// The harnesses: extern "C" so the script finds them by name; noinline/noclone so each is one
// contiguous symbol. Each calls its routine once per golden case and nothing else.
#define HINF_HARNESS extern "C" __attribute__((noinline, noclone))

HINF_HARNESS std::uint32_t icount_h_empty() {
  for (std::uint32_t i = 0; i < count_of(kMulQ31Cases); ++i) icount_w_empty(kMulQ31Cases[i].a, kMulQ31Cases[i].b);
  return count_of(kMulQ31Cases);
}
HINF_HARNESS std::uint32_t icount_h_mul_q31() {
  for (const BinCase& c : kMulQ31Cases) g_icount_sink = static_cast<std::uint32_t>(icount_w_mul_q31(c.a, c.b));
  return count_of(kMulQ31Cases);
}
HINF_HARNESS std::uint32_t icount_h_mul_shift() {
  for (const MulShiftCase& c : kMulShiftCases)
    g_icount_sink = static_cast<std::uint32_t>(icount_w_mul_shift(c.a, c.b, c.shift));
  return count_of(kMulShiftCases);
}
HINF_HARNESS std::uint32_t icount_h_add_sat() {
  for (const BinCase& c : kAddSatCases) g_icount_sink = static_cast<std::uint32_t>(icount_w_add_sat(c.a, c.b));
  return count_of(kAddSatCases);
}
HINF_HARNESS std::uint32_t icount_h_sub_sat() {
  for (const BinCase& c : kSubSatCases) g_icount_sink = static_cast<std::uint32_t>(icount_w_sub_sat(c.a, c.b));
  return count_of(kSubSatCases);
}
HINF_HARNESS std::uint32_t icount_h_sincos() {
  for (const SinCosCase& c : kSinCosCases) {
    const fx::SinCos sc = fx::sincos(c.theta_q32);
    g_icount_sink = static_cast<std::uint32_t>(sc.sin) ^ static_cast<std::uint32_t>(sc.cos);
  }
  return count_of(kSinCosCases);
}
HINF_HARNESS std::uint32_t icount_h_isqrt64() {
  for (const Isqrt64Case& c : kIsqrt64Cases) g_icount_sink = fx::isqrt64(c.v);
  return count_of(kIsqrt64Cases);
}
HINF_HARNESS std::uint32_t icount_h_sqrt_q31() {
  for (const UnaryCase& c : kSqrtQ31Cases) g_icount_sink = static_cast<std::uint32_t>(fx::sqrt_q31(c.x));
  return count_of(kSqrtQ31Cases);
}
HINF_HARNESS std::uint32_t icount_h_hypot_q31() {
  for (const BinCase& c : kHypotQ31Cases) g_icount_sink = static_cast<std::uint32_t>(fx::hypot_q31(c.a, c.b));
  return count_of(kHypotQ31Cases);
}

HINF_HARNESS std::uint32_t icount_h_clarke2() {
  for (const Clarke2Case& c : kClarke2Cases) {
    const foc::AlphaBeta y = icount_w_clarke2(c.i_a, c.i_b);
    g_icount_sink = static_cast<std::uint32_t>(y.alpha) ^ static_cast<std::uint32_t>(y.beta);
  }
  return count_of(kClarke2Cases);
}
HINF_HARNESS std::uint32_t icount_h_clarke3() {
  for (const Clarke3Case& c : kClarke3Cases) {
    const foc::AlphaBeta y = icount_w_clarke3(c.i_a, c.i_b, c.i_c);
    g_icount_sink = static_cast<std::uint32_t>(y.alpha) ^ static_cast<std::uint32_t>(y.beta);
  }
  return count_of(kClarke3Cases);
}
HINF_HARNESS std::uint32_t icount_h_park() {
  for (const RotCase& c : kParkCases) {
    const foc::DQ y = icount_w_park(foc::AlphaBeta{c.x0, c.x1}, fx::SinCos{c.sin, c.cos});
    g_icount_sink = static_cast<std::uint32_t>(y.d) ^ static_cast<std::uint32_t>(y.q);
  }
  return count_of(kParkCases);
}
HINF_HARNESS std::uint32_t icount_h_inv_park() {
  for (const RotCase& c : kInvParkCases) {
    const foc::AlphaBeta y = icount_w_inv_park(foc::DQ{c.x0, c.x1}, fx::SinCos{c.sin, c.cos});
    g_icount_sink = static_cast<std::uint32_t>(y.alpha) ^ static_cast<std::uint32_t>(y.beta);
  }
  return count_of(kInvParkCases);
}
HINF_HARNESS std::uint32_t icount_h_svpwm() {
  for (const SvpwmCase& c : kSvpwmCases) {
    const foc::SvpwmOut y = foc::svpwm(foc::AlphaBeta{c.alpha, c.beta}, c.period_ticks);
    g_icount_sink = y.compare.a ^ (std::uint32_t{y.compare.b} << 16U) ^ y.compare.c ^ (y.clipped ? 1U : 0U);
  }
  return count_of(kSvpwmCases);
}
HINF_HARNESS std::uint32_t icount_h_limit_voltage() {
  for (const LimitCase& c : kLimitVoltageCases) {
    const foc::VoltageLimitOut y = foc::limit_voltage(foc::DQ{c.d, c.q}, c.v_max);
    g_icount_sink = static_cast<std::uint32_t>(y.v.d) ^ static_cast<std::uint32_t>(y.v.q) ^ (y.limited ? 1U : 0U);
  }
  return count_of(kLimitVoltageCases);
}

namespace hinf::golden {

void icount_run_all(Printer& out) {
  struct Entry {
    const char* name;
    const char* harness;
    std::uint32_t (*run)();
    const void* entry;
  };
  const Entry entries[] = {
      {"empty_call", "icount_h_empty", icount_h_empty, reinterpret_cast<const void*>(&icount_w_empty)},
      {"mul_q31", "icount_h_mul_q31", icount_h_mul_q31, reinterpret_cast<const void*>(&icount_w_mul_q31)},
      {"mul_shift", "icount_h_mul_shift", icount_h_mul_shift, reinterpret_cast<const void*>(&icount_w_mul_shift)},
      {"add_sat", "icount_h_add_sat", icount_h_add_sat, reinterpret_cast<const void*>(&icount_w_add_sat)},
      {"sub_sat", "icount_h_sub_sat", icount_h_sub_sat, reinterpret_cast<const void*>(&icount_w_sub_sat)},
      {"sincos", "icount_h_sincos", icount_h_sincos, reinterpret_cast<const void*>(&fx::sincos)},
      {"isqrt64", "icount_h_isqrt64", icount_h_isqrt64, reinterpret_cast<const void*>(&fx::isqrt64)},
      {"sqrt_q31", "icount_h_sqrt_q31", icount_h_sqrt_q31, reinterpret_cast<const void*>(&fx::sqrt_q31)},
      {"hypot_q31", "icount_h_hypot_q31", icount_h_hypot_q31, reinterpret_cast<const void*>(&fx::hypot_q31)},
      {"clarke2", "icount_h_clarke2", icount_h_clarke2, reinterpret_cast<const void*>(&icount_w_clarke2)},
      {"clarke3", "icount_h_clarke3", icount_h_clarke3, reinterpret_cast<const void*>(&icount_w_clarke3)},
      {"park", "icount_h_park", icount_h_park, reinterpret_cast<const void*>(&icount_w_park)},
      {"inv_park", "icount_h_inv_park", icount_h_inv_park, reinterpret_cast<const void*>(&icount_w_inv_park)},
      {"svpwm", "icount_h_svpwm", icount_h_svpwm, reinterpret_cast<const void*>(&foc::svpwm)},
      {"limit_voltage", "icount_h_limit_voltage", icount_h_limit_voltage,
       reinterpret_cast<const void*>(&foc::limit_voltage)},
  };
  for (const Entry& e : entries) {
    const std::uint32_t calls = e.run();
    report(out, e.name, e.harness, e.entry, calls);
  }
}

}  // namespace hinf::golden
