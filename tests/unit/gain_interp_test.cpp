// Gain-table interpolation vs double on a synthetic table built here (the gain tool's tables are
// not needed), and the double-buffer protocol.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "control/gain_interp.h"

namespace {

using namespace hinf::ctl;

// Synthetic table: 7 grid points (non-uniform, negative and positive), 5 entries with different
// shifts and signs, mantissas from smooth functions.
struct Synthetic {
  static constexpr int kP = 7, kE = 5;
  std::int32_t grid[kP];
  std::int8_t shift[kE] = {30, 20, 8, 40, -3};
  std::int32_t mant[kP * kE];
  GainTable table{};
  Synthetic() {
    const double gx[kP] = {-2.0, -1.25, -0.5, 0.0, 0.1, 1.0, 2.0};  // A, grid_shift 28
    for (int k = 0; k < kP; ++k) grid[k] = static_cast<std::int32_t>(std::lround(gx[k] * (1 << 28)));
    for (int k = 0; k < kP; ++k) {
      for (int e = 0; e < kE; ++e) {
        const double v = std::sin(1.3 * gx[k] + e) * (e % 2 ? -1 : 1);  // in [-1, 1]
        mant[k * kE + e] = static_cast<std::int32_t>(std::lround(v * 1073741823.0));
      }
    }
    table.header = GainTableHeader{kGainTableFormatVersion, "synthetic", ScheduleVariable::kIStar_A, kP, kE, 28, 50000U, 0U, 0U};
    table.grid_mantissa = grid;
    table.entry_shift = shift;
    table.mantissa = mant;
  }
  // double-precision linear interpolation of the same table, in mantissa units
  double ref(double x_grid, int e) const {
    if (x_grid <= grid[0]) return mant[e];
    if (x_grid >= grid[kP - 1]) return mant[(kP - 1) * kE + e];
    int k = 0;
    while (!(x_grid < grid[k + 1])) ++k;
    const double t = (x_grid - grid[k]) / (static_cast<double>(grid[k + 1]) - grid[k]);
    return mant[k * kE + e] + t * (static_cast<double>(mant[(k + 1) * kE + e]) - mant[k * kE + e]);
  }
};

// The int16 storage (gain_table.h: per-entry int32 base + int16 offsets): the same table
// interpolates exactly like its int32 copy (base + offset), verifies, and the checker rejects both
// or neither storage, a missing base, an INT16_MIN offset and a flipped bit (base or offset).
TEST(GainInterp, Int16StorageInterpolatesLikeInt32AndIsVerified) {
  Synthetic s;
  std::vector<std::int16_t> m16(Synthetic::kP * Synthetic::kE);
  std::vector<std::int32_t> m32(m16.size()), base(Synthetic::kE);
  for (int e = 0; e < Synthetic::kE; ++e) base[static_cast<std::size_t>(e)] = 1000000 * (e - 2);  // per-entry base
  for (std::size_t i = 0; i < m16.size(); ++i) {
    m16[i] = static_cast<std::int16_t>(s.mant[i] >> 17);
    m32[i] = base[i % Synthetic::kE] + m16[i];
  }
  GainTable t16 = s.table, t32 = s.table;
  t16.mantissa = nullptr;
  t16.mantissa16 = m16.data();
  t16.mantissa_base = base.data();
  t32.mantissa = m32.data();
  t16.header.crc32 = gain_table_payload_crc32(t16);
  t32.header.crc32 = gain_table_payload_crc32(t32);
  EXPECT_NE(t16.header.crc32, t32.header.crc32);  // 2 bytes per mantissa vs 4
  EXPECT_EQ(verify_gain_table(t16, 0U), GainTableStatus::kOk);
  std::int32_t a[Synthetic::kE], b[Synthetic::kE];
  for (double x = -2.5; x <= 2.5; x += 0.01) {
    const auto xg = static_cast<std::int32_t>(std::lround(x * (1 << 28)));
    gain_interp(t16, xg, a);
    gain_interp(t32, xg, b);
    for (int e = 0; e < Synthetic::kE; ++e) ASSERT_EQ(a[e], b[e]) << "x " << x << " entry " << e;
  }
  GainTable both = t16;
  both.mantissa = m32.data();
  EXPECT_EQ(verify_gain_table(both, 0U), GainTableStatus::kNullPointer);
  GainTable neither = t16;
  neither.mantissa16 = nullptr;
  EXPECT_EQ(verify_gain_table(neither, 0U), GainTableStatus::kNullPointer);
  GainTable no_base = t16;
  no_base.mantissa_base = nullptr;
  EXPECT_EQ(verify_gain_table(no_base, 0U), GainTableStatus::kNullPointer);
  base[1] ^= 0x10;  // the base is under the CRC too
  EXPECT_EQ(verify_gain_table(t16, 0U), GainTableStatus::kCrcMismatch);
  base[1] ^= 0x10;
  m16[3] ^= 0x0100;
  EXPECT_EQ(verify_gain_table(t16, 0U), GainTableStatus::kCrcMismatch);
  m16[3] = INT16_MIN;
  EXPECT_EQ(verify_gain_table(t16, 0U), GainTableStatus::kBadMantissa);
}

TEST(GainInterp, MatchesDoubleInterpolationWithin1Lsb) {
  const Synthetic s;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ux(-2.5, 2.5);
  double worst = 0;
  std::int32_t out[Synthetic::kE];
  for (int n = 0; n < 100000; ++n) {
    const auto x = static_cast<std::int32_t>(std::lround(ux(rng) * (1 << 28)));
    gain_interp(s.table, x, out);
    for (int e = 0; e < Synthetic::kE; ++e) worst = std::max(worst, std::fabs(out[e] - s.ref(x, e)));
  }
  // t is rounded to Q1.31 (0.5 * 2^-31 relative) and the product once (0.5 LSB): < 1 LSB
  EXPECT_LT(worst, 1.0);
  std::printf("gain interpolation: max |error| %.3f LSB of the entry mantissa\n", worst);
}

TEST(GainInterp, ExactAtGridPointsAndClampedOutside) {
  const Synthetic s;
  std::int32_t out[Synthetic::kE];
  for (int k = 0; k < Synthetic::kP; ++k) {
    gain_interp(s.table, s.grid[k], out);
    for (int e = 0; e < Synthetic::kE; ++e) EXPECT_EQ(out[e], s.mant[k * Synthetic::kE + e]) << k << "," << e;
  }
  gain_interp(s.table, s.grid[0] - 12345, out);
  for (int e = 0; e < Synthetic::kE; ++e) EXPECT_EQ(out[e], s.mant[e]);
  gain_interp(s.table, 2147483647, out);
  for (int e = 0; e < Synthetic::kE; ++e) EXPECT_EQ(out[e], s.mant[(Synthetic::kP - 1) * Synthetic::kE + e]);
}

// The returned resolution is the width of the interval used (the scheduling step of
// drive/laws.h rests on it): inside, at a grid point (the interval above it, the last one at the
// top end) and outside the grid (the end interval's).
TEST(GainInterp, ReturnsTheWidthOfTheIntervalUsed) {
  const Synthetic s;
  std::int32_t out[Synthetic::kE];
  const auto width = [&s](int k) { return static_cast<std::uint32_t>(s.grid[k + 1] - s.grid[k]); };
  for (int k = 0; k + 1 < Synthetic::kP; ++k) {
    EXPECT_EQ(gain_interp(s.table, s.grid[k], out), width(k)) << k;
    EXPECT_EQ(gain_interp(s.table, s.grid[k + 1] - 1, out), width(k)) << k;
  }
  EXPECT_EQ(gain_interp(s.table, s.grid[Synthetic::kP - 1], out), width(Synthetic::kP - 2));
  EXPECT_EQ(gain_interp(s.table, -2147483647 - 1, out), width(0));
  EXPECT_EQ(gain_interp(s.table, 2147483647, out), width(Synthetic::kP - 2));
}

TEST(GainInterp, ExtremeMantissasDoNotOverflow) {
  Synthetic s;
  for (int e = 0; e < Synthetic::kE; ++e) {
    s.mant[2 * Synthetic::kE + e] = 2147483647;
    s.mant[3 * Synthetic::kE + e] = -2147483647;
  }
  std::int32_t out[Synthetic::kE];
  gain_interp(s.table, (s.grid[2] + s.grid[3]) / 2, out);
  for (int e = 0; e < Synthetic::kE; ++e) EXPECT_LE(std::abs(out[e]), 1) << "midpoint of +max and -max";
  gain_interp(s.table, s.grid[3] - 1, out);
  for (int e = 0; e < Synthetic::kE; ++e) EXPECT_LT(out[e], -2147483000);
  // the top end is the last interval at t = 1: d * t with |d| = 2^32 - 2 stays exact
  for (int e = 0; e < Synthetic::kE; ++e) {
    s.mant[(Synthetic::kP - 2) * Synthetic::kE + e] = 2147483647;
    s.mant[(Synthetic::kP - 1) * Synthetic::kE + e] = -2147483647;
  }
  gain_interp(s.table, s.grid[Synthetic::kP - 1], out);
  for (int e = 0; e < Synthetic::kE; ++e) EXPECT_EQ(out[e], -2147483647);
}

// The double-buffer protocol: what the ISR sees is always one complete interpolation, the one
// published last, whatever the main loop is in the middle of writing.
TEST(GainInterp, DoubleBufferIsrSeesOnlyCompleteBuffers) {
  const Synthetic s;
  GainBuffer<Synthetic::kE> buf;
  std::int32_t a[Synthetic::kE], b[Synthetic::kE];
  gain_interp(s.table, s.grid[1], a);
  gain_interp(s.table, s.grid[5], b);
  auto isr_sees = [&](const std::int32_t* expect) {  // an "ISR" between any two main-loop steps
    const std::int32_t* q = buf.latest();
    for (int e = 0; e < Synthetic::kE; ++e) EXPECT_EQ(q[e], expect[e]) << e;
  };
  // first publication
  std::int32_t* w = buf.begin_write();
  gain_interp(s.table, s.grid[1], w);
  const std::uint8_t before = buf.ready_index();
  buf.publish();
  EXPECT_NE(buf.ready_index(), before);
  isr_sees(a);
  const std::int32_t* first = buf.latest();
  // second: the writer fills the other array entry by entry; the ISR keeps seeing `a`
  w = buf.begin_write();
  EXPECT_NE(w, buf.latest()) << "the writer never gets the published array";
  for (int e = 0; e < Synthetic::kE; ++e) {
    w[e] = b[e];
    isr_sees(a);
  }
  buf.publish();
  isr_sees(b);
  // third: the writer now gets the array the ISR saw before (no ISR can still be reading it)
  EXPECT_EQ(buf.begin_write(), first);
  EXPECT_NE(buf.begin_write(), buf.latest());
}

}  // namespace
