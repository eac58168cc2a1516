// The run-time table image `<dir>/<design>_gains.bin` and the motor check against the firmware's
// fixed-point paths (firmware/control/motor_limits.h). Format: tools/hinf_gains/README.md,
// "Run-time table image".
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "config/board.h"
#include "control/motor_limits.h"
#include "design.h"
#include "table.h"

namespace hinf::gains {

inline constexpr std::uint32_t kImageMagic = 0x49544748U;  // "HGTI" little-endian
inline constexpr std::uint16_t kImageFormatVersion = 1U;
inline constexpr std::uint16_t kImageHeaderBytes = 108U;
inline constexpr std::uint16_t kImageCoeffBytes = 128U;

// The firmware's per-unit bases of a board (units/per_unit.h): 2^bits counts per unit.
ctl::FeedforwardParams firmware_params(const Motor& m, const hinf::config::Board& b);

// Empty when the motor fits; else "<param> = <value> is out of range: ...; the firmware's
// fixed-point paths hold <lo> .. <hi> <unit> with this motor's other constants (<why>)".
std::string motor_range_error(const Motor& m, const hinf::config::Board& b);
// The same for what a design's own law adds ([adapt]: the R estimate's clamp); "" when it fits.
std::string adapt_range_error(const Design& d, const hinf::config::Board& b);

// The image bytes (CRC-32 last).
std::vector<std::uint8_t> write_image(const TableSpec& t, const Quantised& q, const Motor& m, const hinf::config::Board& b);

}  // namespace hinf::gains
