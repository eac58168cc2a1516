// Golden-vector generator: runs the HOST build of the firmware core (hinf_fw) on deterministic
// inputs (edges, table boundaries, +-90/180 deg, INT32_MIN, seeded random) and writes the
// inputs with the host's outputs as a C++ header. The Cortex-M4 runner (tests/target/) replays
// the header under QEMU and requires bit-identical results.
//
// Usage: golden_gen <output-file>
// The checked-in copy is tests/target/golden/golden_vectors.h; the host test
// golden.up_to_date regenerates into the build tree and fails if the two differ.
// Regenerate on purpose: cmake --build build/host --target golden_regen
#include "config/exit_codes.h"
#include <array>
#include <cinttypes>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "fixed/angle.h"
#include "fixed/q.h"
#include "foc/transforms.h"
#include "golden_types.h"

using namespace hinf;
using namespace hinf::golden;

namespace {

// splitmix64: tiny, fully specified PRNG (the standard distributions are not portable).
struct Rng {
  std::uint64_t s;
  std::uint64_t next() {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30U)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27U)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31U);
  }
  std::uint32_t u32() { return static_cast<std::uint32_t>(next() >> 32U); }
  std::int32_t i32() { return static_cast<std::int32_t>(u32()); }
  // Random magnitude: a random number of significant bits (1..31), random sign. Exercises
  // small values and rounding, not just full-scale ones.
  std::int32_t i32_scaled() {
    const unsigned bits = 1U + static_cast<unsigned>(next() % 31U);
    const std::int32_t m = static_cast<std::int32_t>(u32() >> (32U - bits));  // < 2^31
    return (next() & 1U) ? -m : m;
  }
  std::uint64_t u64_scaled() {
    const unsigned bits = 1U + static_cast<unsigned>(next() % 64U);
    return bits == 64U ? next() : (next() >> (64U - bits));
  }
};

constexpr std::int32_t kInt32Min = std::numeric_limits<std::int32_t>::min();

// Edge values of a q31 argument.
const std::vector<std::int32_t>& q31_edges() {
  static const std::vector<std::int32_t> e = {
      0, 1, -1, 2, -2, 3, fx::kQ31Max, fx::kQ31Min, kInt32Min, fx::kQ31Max - 1,
      fx::kQ31Half, -fx::kQ31Half, fx::kQ31Half + 1, fx::kQ31Half - 1,
      0x5A82799A /* ~1/sqrt(2) */, -0x5A82799A, 0x49E69D16 /* ~1/sqrt(3) */, 0x00010000,
      0x0000FFFF, -0x00010000, 46341, -46341};
  return e;
}

std::string i32s(std::int32_t v) {
  if (v == kInt32Min) return "(-2147483647 - 1)";
  return std::to_string(v);
}
std::string u32s(std::uint32_t v) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%08" PRIX32 "U", v);
  return b;
}
std::string u64s(std::uint64_t v) {
  char b[32];
  std::snprintf(b, sizeof b, "0x%016" PRIX64 "ULL", v);
  return b;
}

struct Writer {
  std::ostringstream out;
  std::size_t total = 0;
  template <class Row>
  void array(const char* type, const char* name, const std::vector<Row>& rows,
             std::string (*fmt)(const Row&)) {
    out << "inline constexpr " << type << " " << name << "[] = {\n";
    for (const Row& r : rows) out << "    {" << fmt(r) << "},\n";
    out << "};\n\n";
    total += rows.size();
  }
};

std::string fmt_bin(const BinCase& c) { return i32s(c.a) + ", " + i32s(c.b) + ", " + i32s(c.out); }
std::string fmt_ms(const MulShiftCase& c) {
  return i32s(c.a) + ", " + i32s(c.b) + ", " + std::to_string(c.shift) + "U, " + i32s(c.out);
}
std::string fmt_sc(const SinCosCase& c) {
  return u32s(c.theta_q32) + ", " + i32s(c.sin) + ", " + i32s(c.cos);
}
std::string fmt_isq(const Isqrt64Case& c) { return u64s(c.v) + ", " + u32s(c.out); }
std::string fmt_un(const UnaryCase& c) { return i32s(c.x) + ", " + i32s(c.out); }

// ---- input sets ----

std::vector<std::pair<std::int32_t, std::int32_t>> pairs_q31(Rng& rng, std::size_t n_random) {
  std::vector<std::pair<std::int32_t, std::int32_t>> p;
  for (std::int32_t a : q31_edges())
    for (std::int32_t b : q31_edges()) p.emplace_back(a, b);
  for (std::size_t i = 0; i < n_random; ++i) p.emplace_back(rng.i32(), rng.i32());
  for (std::size_t i = 0; i < n_random; ++i) p.emplace_back(rng.i32_scaled(), rng.i32_scaled());
  return p;
}

std::vector<BinCase> gen_mul_q31(Rng& rng) {
  std::vector<BinCase> v;
  for (auto [a, b] : pairs_q31(rng, 100)) v.push_back({a, b, fx::mul_q31(a, b)});
  // Rounding ties: a*b with exactly 2^30 in the low 31 bits (ties go up).
  for (std::int32_t a : {1, -1, 3, -3, 5})
    v.push_back({a, fx::kQ31Half, fx::mul_q31(a, fx::kQ31Half)});
  return v;
}

std::vector<BinCase> gen_add(Rng& rng, bool sub) {
  std::vector<BinCase> v;
  for (auto [a, b] : pairs_q31(rng, 60)) v.push_back({a, b, sub ? fx::sub_sat(a, b) : fx::add_sat(a, b)});
  return v;
}

std::vector<MulShiftCase> gen_mul_shift(Rng& rng) {
  std::vector<MulShiftCase> v;
  const unsigned shifts[] = {1U, 2U, 15U, 16U, 30U, 31U, 32U, 33U, 47U, 61U, 62U};
  const std::int32_t ab[] = {0, 1, -1, fx::kQ31Max, fx::kQ31Min, kInt32Min, 0x12345678, -0x0ABCDEF1};
  for (unsigned s : shifts)
    for (std::int32_t a : ab)
      for (std::int32_t b : {std::int32_t{1}, std::int32_t{-1}, fx::kQ31Max, kInt32Min, std::int32_t{0x00F0F0F1}})
        v.push_back({a, b, s, fx::mul_shift(a, b, s)});
  for (int i = 0; i < 200; ++i) {
    const std::int32_t a = (i & 1) ? rng.i32() : rng.i32_scaled();
    const std::int32_t b = (i & 2) ? rng.i32() : rng.i32_scaled();
    const unsigned s = 1U + static_cast<unsigned>(rng.next() % 62U);
    v.push_back({a, b, s, fx::mul_shift(a, b, s)});
  }
  return v;
}

std::vector<SinCosCase> gen_sincos(Rng& rng) {
  std::vector<std::uint32_t> th;
  // Every table entry, and both sides of the nearest-entry rounding boundary (offset 2^23).
  for (std::uint32_t k = 0; k < 256U; ++k) {
    const std::uint32_t base = k << 24U;
    th.push_back(base);
    th.push_back(base + (1U << 23U) - 1U);
    th.push_back(base + (1U << 23U));
  }
  // 0, +-90, 180 deg (and -180 = 180 in a binary angle) with their neighbours.
  for (std::uint32_t c : {0U, fx::kAngleQuarter, fx::kAngleHalf, 3U * fx::kAngleQuarter})
    for (std::uint32_t d : {0U, 1U, 2U, 0xFFFFFFFFU, 0xFFFFFFFEU}) th.push_back(c + d);
  for (int i = 0; i < 256; ++i) th.push_back(rng.u32());
  std::vector<SinCosCase> v;
  for (std::uint32_t t : th) {
    const fx::SinCos sc = fx::sincos(t);
    v.push_back({t, sc.sin, sc.cos});
  }
  return v;
}

std::vector<Isqrt64Case> gen_isqrt64(Rng& rng) {
  std::vector<std::uint64_t> x = {0U, 1U, 2U, 3U, 4U, 5U, 8U, 9U, 15U, 16U,
                                  0xFFFFFFFFFFFFFFFFULL, 0xFFFFFFFE00000001ULL /* (2^32-1)^2 */,
                                  0xFFFFFFFE00000000ULL, 1ULL << 62U, (1ULL << 62U) - 1U,
                                  1ULL << 63U, (1ULL << 63U) - 1U, 1ULL << 32U, (1ULL << 32U) - 1U};
  for (int i = 0; i < 60; ++i) {
    const std::uint64_t r = rng.u32();
    x.push_back(r * r);
    if (r != 0U) x.push_back(r * r - 1U);
  }
  for (int i = 0; i < 150; ++i) x.push_back(rng.u64_scaled());
  std::vector<Isqrt64Case> v;
  for (std::uint64_t a : x) v.push_back({a, fx::isqrt64(a)});
  return v;
}

std::vector<UnaryCase> gen_sqrt_q31(Rng& rng) {
  std::vector<std::int32_t> x = q31_edges();
  for (int i = 0; i < 100; ++i) x.push_back(rng.i32_scaled());
  for (int i = 0; i < 60; ++i) x.push_back(static_cast<std::int32_t>(rng.u32() >> 1U));
  std::vector<UnaryCase> v;
  for (std::int32_t a : x) v.push_back({a, fx::sqrt_q31(a)});
  return v;
}

std::vector<BinCase> gen_hypot(Rng& rng) {
  std::vector<BinCase> v;
  for (auto [a, b] : pairs_q31(rng, 60)) v.push_back({a, b, fx::hypot_q31(a, b)});
  return v;
}


// ---- FOC transforms ----

// A shorter edge list for the 2- and 3-argument transforms (keeps the vector count modest).
const std::vector<std::int32_t>& foc_edges() {
  static const std::vector<std::int32_t> e = {0, 1, -1, fx::kQ31Max, fx::kQ31Min, kInt32Min,
                                              fx::kQ31Half, -fx::kQ31Half, 0x5A82799A, -0x5A82799A};
  return e;
}

// Angles for the rotations: table entries and their rounding boundaries at a coarser step,
// 0/+-90/180 deg and neighbours, random.
std::vector<std::uint32_t> foc_angles(Rng& rng, int n_random) {
  std::vector<std::uint32_t> th;
  for (std::uint32_t k = 0; k < 256U; k += 16U) {
    th.push_back(k << 24U);
    th.push_back((k << 24U) + (1U << 23U));
  }
  for (std::uint32_t c : {0U, fx::kAngleQuarter, fx::kAngleHalf, 3U * fx::kAngleQuarter})
    for (std::uint32_t d : {1U, 0xFFFFFFFFU}) th.push_back(c + d);
  for (int i = 0; i < n_random; ++i) th.push_back(rng.u32());
  return th;
}

std::string fmt_c2(const Clarke2Case& c) {
  return i32s(c.i_a) + ", " + i32s(c.i_b) + ", " + i32s(c.alpha) + ", " + i32s(c.beta);
}
std::string fmt_c3(const Clarke3Case& c) {
  return i32s(c.i_a) + ", " + i32s(c.i_b) + ", " + i32s(c.i_c) + ", " + i32s(c.alpha) + ", " + i32s(c.beta);
}
std::string fmt_rot(const RotCase& c) {
  return i32s(c.x0) + ", " + i32s(c.x1) + ", " + i32s(c.sin) + ", " + i32s(c.cos) + ", " + i32s(c.y0) + ", " +
         i32s(c.y1);
}
std::string fmt_sv(const SvpwmCase& c) {
  return i32s(c.alpha) + ", " + i32s(c.beta) + ", " + std::to_string(c.period_ticks) + "U, " +
         std::to_string(c.cmp_a) + "U, " + std::to_string(c.cmp_b) + "U, " + std::to_string(c.cmp_c) + "U, " +
         std::to_string(c.clipped) + "U";
}
std::string fmt_lim(const LimitCase& c) {
  return i32s(c.d) + ", " + i32s(c.q) + ", " + i32s(c.v_max) + ", " + i32s(c.d_out) + ", " + i32s(c.q_out) +
         ", " + std::to_string(c.limited) + "U";
}

std::vector<Clarke2Case> gen_clarke2(Rng& rng) {
  std::vector<std::pair<std::int32_t, std::int32_t>> in;
  for (std::int32_t a : foc_edges())
    for (std::int32_t b : foc_edges()) in.emplace_back(a, b);
  for (int i = 0; i < 60; ++i) in.emplace_back(rng.i32(), rng.i32());
  for (int i = 0; i < 60; ++i) in.emplace_back(rng.i32_scaled(), rng.i32_scaled());
  std::vector<Clarke2Case> v;
  for (auto [a, b] : in) {
    const foc::AlphaBeta ab = foc::clarke2(a, b);
    v.push_back({a, b, ab.alpha, ab.beta});
  }
  return v;
}

std::vector<Clarke3Case> gen_clarke3(Rng& rng) {
  std::vector<std::array<std::int32_t, 3>> in;
  const std::int32_t e[] = {0, 1, -1, fx::kQ31Max, fx::kQ31Min, kInt32Min};
  for (std::int32_t a : e)
    for (std::int32_t b : e)
      for (std::int32_t c : e) in.push_back({a, b, c});
  // Balanced currents (a + b + c = 0) of random amplitude and angle, with and without an offset.
  for (int i = 0; i < 100; ++i) {
    const std::int32_t a = rng.i32_scaled() / 2;
    const std::int32_t b = rng.i32_scaled() / 2;
    const std::int32_t off = (i & 1) ? rng.i32_scaled() / 64 : 0;
    in.push_back({fx::add_sat(a, off), fx::add_sat(b, off), fx::add_sat(fx::sub_sat(-a, b), off)});
  }
  for (int i = 0; i < 60; ++i) in.push_back({rng.i32(), rng.i32(), rng.i32()});
  std::vector<Clarke3Case> v;
  for (const auto& t : in) {
    const foc::AlphaBeta ab = foc::clarke3(t[0], t[1], t[2]);
    v.push_back({t[0], t[1], t[2], ab.alpha, ab.beta});
  }
  return v;
}

// park and inv_park share the inputs: (x0, x1) edges/random x (sin, cos) from sincos (the
// routines' contract: sin/cos in the symmetric range, which sincos guarantees) and the exact
// axis values.
std::vector<RotCase> gen_rot(Rng& rng, bool inverse) {
  std::vector<fx::SinCos> scs;
  for (std::uint32_t t : foc_angles(rng, 40)) scs.push_back(fx::sincos(t));
  for (fx::SinCos sc : {fx::SinCos{0, fx::kQ31Max}, fx::SinCos{fx::kQ31Max, 0}, fx::SinCos{0, fx::kQ31Min},
                        fx::SinCos{fx::kQ31Min, 0}, fx::SinCos{0x5A82799A, 0x5A82799A}})
    scs.push_back(sc);
  std::vector<std::pair<std::int32_t, std::int32_t>> xs;
  const std::int32_t e[] = {0, fx::kQ31Max, fx::kQ31Min, kInt32Min, fx::kQ31Half};
  for (std::int32_t a : e)
    for (std::int32_t b : e) xs.emplace_back(a, b);
  std::vector<RotCase> v;
  auto add = [&](std::int32_t x0, std::int32_t x1, fx::SinCos sc) {
    std::int32_t y0, y1;
    if (inverse) {
      const foc::AlphaBeta ab = foc::inv_park(foc::DQ{x0, x1}, sc);
      y0 = ab.alpha;
      y1 = ab.beta;
    } else {
      const foc::DQ dq = foc::park(foc::AlphaBeta{x0, x1}, sc);
      y0 = dq.d;
      y1 = dq.q;
    }
    v.push_back({x0, x1, sc.sin, sc.cos, y0, y1});
  };
  // Every edge pair at the exact axis values and at 45 deg; random inputs at every angle.
  for (std::size_t k = scs.size() - 5; k < scs.size(); ++k)
    for (auto [a, b] : xs) add(a, b, scs[k]);
  for (const fx::SinCos& sc : scs) {
    add(rng.i32(), rng.i32(), sc);
    add(rng.i32_scaled(), rng.i32_scaled(), sc);
    add(kInt32Min, kInt32Min, sc);
    add(fx::kQ31Max, fx::kQ31Max, sc);
  }
  return v;
}

std::vector<SvpwmCase> gen_svpwm(Rng& rng) {
  // 4250 ticks: 20 kHz centre-aligned at 170 MHz (STM32G431); 1 and 65535: the range ends.
  const std::uint16_t periods[] = {1U, 2U, 1000U, 4250U, 65535U};
  std::vector<std::pair<std::int32_t, std::int32_t>> in;
  for (std::int32_t a : foc_edges())
    for (std::int32_t b : foc_edges()) in.emplace_back(a, b);
  // Vectors of magnitude 0 .. 1.2/sqrt(3) of the bus (linear range, hexagon corners, clipping).
  const std::int32_t mags[] = {0, 0x0000FFFF, 0x40000000, fx::q31_from_double(0.5773502691896258 * 0.99),
                               fx::q31_from_double(0.5773502691896258), fx::q31_from_double(0.5773502691896258 * 1.2)};
  for (std::int32_t m : mags)
    for (std::uint32_t t : foc_angles(rng, 0)) {
      const fx::SinCos sc = fx::sincos(t);
      in.emplace_back(fx::mul_q31(m, sc.cos), fx::mul_q31(m, sc.sin));
    }
  for (int i = 0; i < 60; ++i) in.emplace_back(rng.i32() / 2, rng.i32() / 2);
  std::vector<SvpwmCase> v;
  std::size_t k = 0;
  for (auto [a, b] : in) {
    const std::uint16_t p = periods[k++ % (sizeof periods / sizeof periods[0])];
    const foc::SvpwmOut o = foc::svpwm(foc::AlphaBeta{a, b}, p);
    v.push_back({a, b, p, o.compare.a, o.compare.b, o.compare.c, static_cast<std::uint8_t>(o.clipped ? 1U : 0U)});
  }
  // Every edge pair at the ISR's period too.
  for (std::int32_t a : foc_edges())
    for (std::int32_t b : foc_edges()) {
      const foc::SvpwmOut o = foc::svpwm(foc::AlphaBeta{a, b}, 4250U);
      v.push_back({a, b, 4250U, o.compare.a, o.compare.b, o.compare.c, static_cast<std::uint8_t>(o.clipped ? 1U : 0U)});
    }
  return v;
}

std::vector<LimitCase> gen_limit(Rng& rng) {
  const std::int32_t vmax[] = {fx::kQ31Max, fx::kQ31Half, fx::q31_from_double(0.5773502691896258), 1, 0, -1};
  std::vector<LimitCase> v;
  auto add = [&](std::int32_t d, std::int32_t q, std::int32_t m) {
    const foc::VoltageLimitOut o = foc::limit_voltage(foc::DQ{d, q}, m);
    v.push_back({d, q, m, o.v.d, o.v.q, static_cast<std::uint8_t>(o.limited ? 1U : 0U)});
  };
  for (std::int32_t m : vmax)
    for (std::int32_t d : foc_edges())
      for (std::int32_t q : foc_edges()) add(d, q, m);
  // Random requests around the circle (inside, on, outside) at random limits.
  for (int i = 0; i < 150; ++i) {
    const std::int32_t m = static_cast<std::int32_t>(rng.u32() >> 1U) | 1;
    add(rng.i32_scaled(), rng.i32_scaled(), m);
    add(rng.i32(), rng.i32(), m);
  }
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  constexpr const char* kUsage =
      "usage: golden_gen <output-header>\n"
      "Runs the host build of the firmware's fixed-point routines on fixed random inputs and writes\n"
      "the golden vectors of the Cortex-M4 target test (tests/target/golden/golden_vectors.h).\n"
      "exit status (host_sim/README.md): 0 written; 2 usage error or the header not writable.\n";
  if (argc == 2 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h")) {
    std::cout << kUsage;
    return hinf::exit_code::ok;
  }
  if (argc != 2 || argv[1][0] == '-') {
    std::cerr << kUsage;
    return hinf::exit_code::usage;
  }
  Rng rng{0x68696E662D647276ULL};  // fixed seed ("hinf-drv"); changing it changes every file
  Writer w;
  w.out << "// GENERATED by tests/golden/golden_gen.cpp from the HOST build of hinf_fw. DO NOT EDIT.\n"
           "// Regenerate on purpose: cmake --build build/host --target golden_regen\n"
           "// (the host test golden.up_to_date fails while this file and the host build differ).\n"
           "#pragma once\n\n#include \"golden_types.h\"\n\nnamespace hinf::golden {\n\n";
  w.array("BinCase", "kMulQ31Cases", gen_mul_q31(rng), fmt_bin);
  w.array("MulShiftCase", "kMulShiftCases", gen_mul_shift(rng), fmt_ms);
  w.array("BinCase", "kAddSatCases", gen_add(rng, false), fmt_bin);
  w.array("BinCase", "kSubSatCases", gen_add(rng, true), fmt_bin);
  w.array("SinCosCase", "kSinCosCases", gen_sincos(rng), fmt_sc);
  w.array("Isqrt64Case", "kIsqrt64Cases", gen_isqrt64(rng), fmt_isq);
  w.array("UnaryCase", "kSqrtQ31Cases", gen_sqrt_q31(rng), fmt_un);
  w.array("BinCase", "kHypotQ31Cases", gen_hypot(rng), fmt_bin);
  w.array("Clarke2Case", "kClarke2Cases", gen_clarke2(rng), fmt_c2);
  w.array("Clarke3Case", "kClarke3Cases", gen_clarke3(rng), fmt_c3);
  w.array("RotCase", "kParkCases", gen_rot(rng, false), fmt_rot);
  w.array("RotCase", "kInvParkCases", gen_rot(rng, true), fmt_rot);
  w.array("SvpwmCase", "kSvpwmCases", gen_svpwm(rng), fmt_sv);
  w.array("LimitCase", "kLimitVoltageCases", gen_limit(rng), fmt_lim);
  w.out << "}  // namespace hinf::golden\n";

  std::ofstream f(argv[1], std::ios::binary);
  if (!f) {
    std::cerr << "golden_gen: cannot open '" << argv[1] << "' for writing\n";
    return hinf::exit_code::usage;
  }
  f << w.out.str();
  f.close();
  if (!f) {
    std::cerr << "golden_gen: write to '" << argv[1] << "' failed\n";
    return hinf::exit_code::usage;
  }
  std::cout << "golden_gen: " << w.total << " cases -> " << argv[1] << "\n";
  return hinf::exit_code::ok;
}
