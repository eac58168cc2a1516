#include "control/gain_table.h"

#include "util/crc32.h"

namespace hinf::ctl {

std::uint32_t gain_table_payload_crc32(const GainTable& table) {
  using util::crc32_update;
  using util::crc32_update_u16;
  using util::crc32_update_u32;
  const GainTableHeader& h = table.header;
  std::uint32_t c = util::kCrc32Init;
  c = crc32_update_u32(c, h.format_version);
  c = crc32_update(c, static_cast<std::uint8_t>(h.schedule));
  c = crc32_update_u16(c, h.grid_points);
  c = crc32_update_u16(c, h.entry_count);
  c = crc32_update(c, static_cast<std::uint8_t>(h.grid_shift));
  c = crc32_update_u32(c, h.sample_period_ns);
  c = crc32_update_u32(c, h.flags);
  if (h.design_name != nullptr) {
    const char* p = h.design_name;
    for (std::uint32_t n = 0; n <= kGainTableMaxNameLength && *p != '\0'; ++n, ++p) {
      c = crc32_update(c, static_cast<std::uint8_t>(*p));
    }
  }
  c = crc32_update(c, 0U);
  if (table.grid_mantissa != nullptr) {
    for (std::uint32_t k = 0; k < h.grid_points; ++k) {
      c = crc32_update_u32(c, static_cast<std::uint32_t>(table.grid_mantissa[k]));
    }
  }
  if (table.entry_shift != nullptr) {
    for (std::uint32_t e = 0; e < h.entry_count; ++e) {
      c = crc32_update(c, static_cast<std::uint8_t>(table.entry_shift[e]));
    }
  }
  const std::uint32_t n = std::uint32_t{h.grid_points} * std::uint32_t{h.entry_count};
  if (table.mantissa != nullptr) {
    for (std::uint32_t i = 0; i < n; ++i) {
      c = crc32_update_u32(c, static_cast<std::uint32_t>(table.mantissa[i]));
    }
  } else if (table.mantissa16 != nullptr) {
    if (table.mantissa_base != nullptr) {
      for (std::uint32_t e = 0; e < h.entry_count; ++e) c = crc32_update_u32(c, static_cast<std::uint32_t>(table.mantissa_base[e]));
    }
    for (std::uint32_t i = 0; i < n; ++i) {
      const auto u = static_cast<std::uint16_t>(table.mantissa16[i]);
      c = crc32_update(c, static_cast<std::uint8_t>(u & 0xFFU));
      c = crc32_update(c, static_cast<std::uint8_t>(u >> 8U));
    }
  }
  return util::crc32_final(c);
}

GainTableStatus verify_gain_table(const GainTable& table, std::uint32_t required_flags) {
  const GainTableHeader& h = table.header;
  if (h.design_name == nullptr || table.grid_mantissa == nullptr || table.entry_shift == nullptr ||
      (table.mantissa == nullptr) == (table.mantissa16 == nullptr) ||
      (table.mantissa16 == nullptr) != (table.mantissa_base == nullptr)) {
    return GainTableStatus::kNullPointer;
  }
  if (h.format_version != kGainTableFormatVersion) return GainTableStatus::kBadVersion;
  if (h.grid_points < 2U || h.grid_points > kGainTableMaxPoints || h.entry_count == 0U ||
      h.entry_count > kGainTableMaxEntries) {
    return GainTableStatus::kBadSizes;
  }
  std::uint32_t len = 0;
  while (len <= kGainTableMaxNameLength && h.design_name[len] != '\0') ++len;
  if (len == 0U || len > kGainTableMaxNameLength) return GainTableStatus::kBadName;
  if (h.schedule != ScheduleVariable::kIStar_A && h.schedule != ScheduleVariable::kOmegaStar_radps) {
    return GainTableStatus::kBadSchedule;
  }
  for (std::uint32_t k = 1; k < h.grid_points; ++k) {
    if (table.grid_mantissa[k] <= table.grid_mantissa[k - 1U]) {
      return GainTableStatus::kGridNotIncreasing;
    }
  }
  if (h.grid_shift < kGainTableMinShift || h.grid_shift > kGainTableMaxShift) {
    return GainTableStatus::kBadShift;
  }
  for (std::uint32_t e = 0; e < h.entry_count; ++e) {
    const std::int8_t s = table.entry_shift[e];
    if (s < kGainTableMinShift || s > kGainTableMaxShift) return GainTableStatus::kBadShift;
  }
  const std::uint32_t n = std::uint32_t{h.grid_points} * std::uint32_t{h.entry_count};
  for (std::uint32_t i = 0; i < n; ++i) {
    if (table.mantissa != nullptr) {
      if (table.mantissa[i] == INT32_MIN) return GainTableStatus::kBadMantissa;
    } else {
      // base + offset must be a symmetric int32 mantissa
      const std::int64_t m = std::int64_t{table.mantissa_base[i % h.entry_count]} + table.mantissa16[i];
      if (table.mantissa16[i] == INT16_MIN || m <= INT32_MIN || m > INT32_MAX) return GainTableStatus::kBadMantissa;
    }
  }
  if (gain_table_payload_crc32(table) != h.crc32) return GainTableStatus::kCrcMismatch;
  if ((h.flags & required_flags) != required_flags) return GainTableStatus::kMissingFlags;
  return GainTableStatus::kOk;
}

const char* gain_table_status_text(GainTableStatus status) {
  switch (status) {
    case GainTableStatus::kOk: return "ok";
    case GainTableStatus::kNullPointer: return "null pointer";
    case GainTableStatus::kBadVersion: return "format version";
    case GainTableStatus::kBadSizes: return "sizes";
    case GainTableStatus::kBadName: return "design name";
    case GainTableStatus::kBadSchedule: return "schedule variable";
    case GainTableStatus::kGridNotIncreasing: return "grid not increasing";
    case GainTableStatus::kBadShift: return "shift out of range";
    case GainTableStatus::kBadMantissa: return "mantissa out of range";
    case GainTableStatus::kCrcMismatch: return "CRC mismatch";
    case GainTableStatus::kMissingFlags: return "required flag missing";
  }
  return "unknown";
}

}  // namespace hinf::ctl
