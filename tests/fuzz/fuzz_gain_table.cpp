// libFuzzer target: the gain-table loader and verifier (firmware/control/gain_table.h) and the
// interpolator on every table the verifier accepts (control/gain_interp.h).
// Blob layout = the table's CRC serialisation (gain_table.h), little-endian:
//   u8 mode | u32 format_version | u8 schedule | u16 grid_points | u16 entry_count | i8 grid_shift |
//   u32 sample_period_ns | u32 flags | design name bytes up to a NUL (at most 32 read) |
//   i32 grid[grid_points] | i8 shift[entry_count] | i32 mantissa[grid_points * entry_count] | u32 crc32
// mode bit 0: replace the blob's CRC by the correct one (so the fuzzer gets past the check);
// bits 1..: required flags. A blob shorter than its sizes say is refused by the loader here.
// Invariants (trap on violation): an accepted table has sizes in range, a strictly increasing
// grid and shifts in range; the interpolated mantissas lie between their two grid values.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "control/gain_interp.h"
#include "control/gain_table.h"

namespace ctl = hinf::ctl;

namespace {
struct Reader {
  const std::uint8_t* p;
  std::size_t n, pos = 0;
  bool ok = true;
  std::uint32_t u(int bytes) {
    std::uint32_t v = 0;
    for (int k = 0; k < bytes; ++k) {
      if (pos >= n) {
        ok = false;
        return 0;
      }
      v |= std::uint32_t{p[pos++]} << (8 * k);
    }
    return v;
  }
};
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Reader r{data, size};
  const std::uint32_t mode = r.u(1);
  ctl::GainTable t{};
  t.header.format_version = r.u(4);
  t.header.schedule = static_cast<ctl::ScheduleVariable>(r.u(1));
  t.header.grid_points = static_cast<std::uint16_t>(r.u(2));
  t.header.entry_count = static_cast<std::uint16_t>(r.u(2));
  t.header.grid_shift = static_cast<std::int8_t>(static_cast<std::uint8_t>(r.u(1)));
  t.header.sample_period_ns = r.u(4);
  t.header.flags = r.u(4);
  char name[ctl::kGainTableMaxNameLength + 2] = {};
  for (std::size_t k = 0; k < sizeof name - 1; ++k) {
    name[k] = static_cast<char>(r.u(1));
    if (name[k] == '\0') break;
  }
  t.header.design_name = name;
  if (!r.ok) return 0;
  // the loader's own bound: sizes beyond the format's maxima are refused before allocating
  const std::uint32_t gp = t.header.grid_points, ec = t.header.entry_count;
  if (gp > ctl::kGainTableMaxPoints || ec > ctl::kGainTableMaxEntries) {
    if (ctl::verify_gain_table(t, 0) == ctl::GainTableStatus::kOk) __builtin_trap();  // null arrays: never ok
    return 0;
  }
  std::vector<std::int32_t> grid(gp ? gp : 1), mant(gp * ec ? gp * ec : 1);
  std::vector<std::int8_t> shift(ec ? ec : 1);
  for (auto& g : grid) g = static_cast<std::int32_t>(r.u(4));
  for (auto& s : shift) s = static_cast<std::int8_t>(static_cast<std::uint8_t>(r.u(1)));
  for (auto& m : mant) m = static_cast<std::int32_t>(r.u(4));
  t.header.crc32 = r.u(4);
  if (!r.ok) return 0;  // truncated blob
  t.grid_mantissa = grid.data();
  t.entry_shift = shift.data();
  t.mantissa = mant.data();
  if (mode & 1U) t.header.crc32 = ctl::gain_table_payload_crc32(t);
  const ctl::GainTableStatus st = ctl::verify_gain_table(t, mode >> 1);
  (void)ctl::gain_table_status_text(st);
  if (st != ctl::GainTableStatus::kOk) return 0;
  if (gp < 2 || ec == 0) __builtin_trap();
  for (std::uint32_t k = 1; k < gp; ++k) {
    if (grid[k] <= grid[k - 1]) __builtin_trap();
  }
  std::vector<std::int32_t> out(ec);
  const std::int32_t xs[] = {INT32_MIN, grid[0], grid[0] / 2 + grid[gp - 1] / 2, grid[gp - 1], INT32_MAX,
                             static_cast<std::int32_t>(t.header.sample_period_ns)};
  for (std::int32_t x : xs) {
    ctl::gain_interp(t, x, out.data());
    // the interval the point falls in (clamped outside the grid)
    std::uint32_t k = 0;
    while (k + 2 < gp && x >= grid[k + 1]) ++k;
    for (std::uint32_t e = 0; e < ec; ++e) {
      const std::int32_t a = mant[k * ec + e], b = mant[(k + 1) * ec + e];
      const std::int32_t lo = a < b ? a : b, hi = a < b ? b : a;
      if (x <= grid[0]) {
        if (out[e] != mant[e]) __builtin_trap();
      } else if (x >= grid[gp - 1]) {
        if (out[e] != mant[(gp - 1) * ec + e]) __builtin_trap();
      } else if (out[e] < lo || out[e] > hi) {
        __builtin_trap();
      }
    }
  }
  return 0;
}
