// Gain tables generated offline by tools/hinf_gains: format, layout and the firmware check.
//
// A table holds, for each point of a 1-D scheduling grid (i* in A for the `paper` design,
// omega* in rad/s for `robust`), `entry_count` gains in block floating point:
//     value = mantissa * 2^-shift        (mantissa int32 or int16, symmetric range; shift int8)
// The shift belongs to the ENTRY (the column), shared by every grid point, so the firmware can
// interpolate mantissas between two grid points with integer arithmetic and apply the shift
// once. The tool chooses each shift so the largest |mantissa| of that entry over the grid is
// <= 2^(31 - headroom_bits) (default one bit of headroom). The firmware never computes a scale.
//
// Layout (documented for the run-time interpolator, which lives in the control law):
//   grid_mantissa[k], k = 0..grid_points-1, strictly increasing; grid value = grid_mantissa[k] *
//       2^-grid_shift (A or rad/s, see `schedule`).
//   entry_shift[e],  e = 0..entry_count-1.
//   mantissa[k * entry_count + e]  (point-major: one row of entry_count values per grid point),
//       stored as int32 (`mantissa`) or, for a table quantised to <= 16 bits (design file
//       [table] mantissa_bits), as int16 offsets from a per-entry int32 base: mantissa =
//       mantissa_base[e] + mantissa16[k * entry_count + e] (half the flash; the shift is chosen for
//       the entry's RANGE over the grid, so an entry that varies little about a large value keeps
//       its resolution). Exactly one of `mantissa` and `mantissa16` is set; `mantissa_base` goes
//       with `mantissa16`.
//   The meaning of entry e (matrix and index) is listed in the generated header as
//   k<Design>EntryNames and k<Design>Entry_<name> index constants.
//
// CRC-32 (util/crc32.h, IEEE 802.3) over the payload, serialised little-endian field by field:
//   format_version u32, schedule u8, grid_points u16, entry_count u16, grid_shift u8 (two's
//   complement), sample_period_ns u32, flags u32, design_name bytes up to and including its NUL,
//   grid_mantissa[] (u32 each), entry_shift[] (u8 each), mantissa[] (u32 each, point-major; for
//   an int16 table: mantissa_base[] (u32 each), then mantissa16[] (u16 each, point-major)).
// The tool computes the same serialisation; header.crc32 holds the result.
//
// Firmware rules: integer only, no heap, no exceptions, no asserts: verify_gain_table returns a
// status code and the caller refuses a table that is not kOk.
#pragma once

#include <cstdint>

namespace hinf::ctl {

inline constexpr std::uint32_t kGainTableFormatVersion = 1U;
inline constexpr std::uint16_t kGainTableMaxPoints = 512U;
inline constexpr std::uint16_t kGainTableMaxEntries = 256U;
inline constexpr std::int8_t kGainTableMinShift = -32;  // value up to 2^63 (never needed)
inline constexpr std::int8_t kGainTableMaxShift = 62;   // mul_shift() accepts 1..62
inline constexpr std::uint32_t kGainTableMaxNameLength = 31U;

// Flag bits of GainTableHeader::flags.
// Set when the tool verified the discrete closed loop (exact ZOH, one-period computation delay)
// has spectral radius < 1 at every grid point (and, for `robust`, every grid midpoint).
inline constexpr std::uint32_t kGainTableFlagDiscreteLoopStable = 1U << 0U;

enum class ScheduleVariable : std::uint8_t {
  kIStar_A = 1U,          // paper: virtual current reference i* in A
  kOmegaStar_radps = 2U,  // robust: speed reference omega* in rad/s (mechanical)
};

enum class GainTableStatus : std::uint8_t {
  kOk = 0U,
  kNullPointer = 1U,         // a data pointer or the design name is null
  kBadVersion = 2U,          // format_version != kGainTableFormatVersion
  kBadSizes = 3U,            // grid_points < 2 or > max, entry_count 0 or > max
  kBadName = 4U,             // design name empty or longer than kGainTableMaxNameLength
  kBadSchedule = 5U,         // unknown ScheduleVariable
  kGridNotIncreasing = 6U,   // grid_mantissa not strictly increasing
  kBadShift = 7U,            // a shift outside [kGainTableMinShift, kGainTableMaxShift]
  kBadMantissa = 8U,         // a mantissa equal to INT32_MIN / INT16_MIN (outside the symmetric range)
  kCrcMismatch = 9U,         // payload CRC-32 differs from header.crc32
  kMissingFlags = 10U,       // a flag the caller requires is not set
};

struct GainTableHeader {
  std::uint32_t format_version;
  const char* design_name;  // NUL-terminated, 1..kGainTableMaxNameLength characters
  ScheduleVariable schedule;
  std::uint16_t grid_points;
  std::uint16_t entry_count;
  std::int8_t grid_shift;  // grid value = grid_mantissa * 2^-grid_shift
  std::uint32_t sample_period_ns;
  std::uint32_t flags;
  std::uint32_t crc32;
};

struct GainTable {
  GainTableHeader header;
  const std::int32_t* grid_mantissa;  // [grid_points]
  const std::int8_t* entry_shift;     // [entry_count]
  const std::int32_t* mantissa;       // [grid_points * entry_count], point-major (or nullptr)
  const std::int16_t* mantissa16;     // int16 offsets [grid_points * entry_count] (or nullptr); exactly one is non-null
  const std::int32_t* mantissa_base;  // [entry_count], with mantissa16 (else nullptr)
};

// Mantissa i (point-major index) of either storage: int32, or base + int16 offset (the sum is
// checked to lie in the symmetric int32 range by verify_gain_table). Exact. MAIN LOOP (gain_interp).
inline std::int32_t gain_mantissa(const GainTable& t, std::uint32_t i) {
  if (t.mantissa != nullptr) return t.mantissa[i];
  return t.mantissa_base[i % t.header.entry_count] + std::int32_t{t.mantissa16[i]};
}

// CRC-32 of the payload as described above (does not read header.crc32).
std::uint32_t gain_table_payload_crc32(const GainTable& table);

// Checks version, sizes, name, schedule, grid order, shifts, mantissas, CRC, and that every bit
// of `required_flags` is set in header.flags. Returns the first failing condition. Integer only.
GainTableStatus verify_gain_table(const GainTable& table, std::uint32_t required_flags);

// Short fixed text for a status (for logs and the command protocol).
const char* gain_table_status_text(GainTableStatus status);

}  // namespace hinf::ctl
