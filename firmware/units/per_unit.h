// Per-unit bases of the firmware, derived at compile time from the board file
// (board/board_config.h). Integer conversions only at run time.
//
// Bases: one per unit = 2^adc_bits ADC counts, so a raw count converts to Q1.31 by a SHIFT:
//   current  i_pu = (counts << (31 - bits)) - offset_pu,  I_base_A = 2^bits * current_A_per_count
//            (12-bit board: I_base = 4.001 A; measurable range about +-2.0 A = +-0.5 pu)
//   bus      v_bus_pu = counts << (31 - bits),           V_base_V = 2^bits * bus_V_per_count
//            (12-bit board: V_base = 63.46 V; every voltage in the firmware uses this base)
// Positive current flows into the motor (board file note). Speeds: Q15.16 rad/s (mechanical),
// as the reference generator (control/reference.h). Angle: angle_q32.
#pragma once

#include <cstdint>

#include "board/board_config.h"
#include "fixed/q.h"

namespace hinf::pu {

inline constexpr unsigned kAdcToQ31Shift = 31U - board::adc_bits;
inline constexpr double kIBase_A = static_cast<double>(1U << board::adc_bits) * board::current_A_per_count;
inline constexpr double kVBase_V = static_cast<double>(1U << board::adc_bits) * board::bus_V_per_count;
inline constexpr std::uint32_t kPwmPeriodsPerSecond = static_cast<std::uint32_t>(board::f_pwm_Hz + 0.5);
static_assert(static_cast<double>(kPwmPeriodsPerSecond) == board::f_pwm_Hz, "integer PWM frequency");
static_assert(board::adc_bits >= 8U && board::adc_bits <= 16U, "ADC width");

// The bases as a link-time token: each library compiled against them defines the token of its
// layer (control/bases.cpp, drive/bases.cpp), an image references the tokens of its own board's
// bases (hal/stm32g4 src/bases_check.cpp), so an image whose libraries were compiled with another
// board's bases does not link (undefined bases_token<layer, I_base uA, V_base uV, f_pwm Hz>).
enum class BasesLayer : std::uint8_t { control = 0U, drive = 1U };
template <BasesLayer kLayer, std::uint32_t kIBase_uA, std::uint32_t kVBase_uV, std::uint32_t kPwm_Hz>
void bases_token();  // (defined by the libraries only)
inline constexpr std::uint32_t kIBaseToken_uA = static_cast<std::uint32_t>(kIBase_A * 1e6 + 0.5);
inline constexpr std::uint32_t kVBaseToken_uV = static_cast<std::uint32_t>(kVBase_V * 1e6 + 0.5);
static_assert(kIBase_A * 1e6 < 4294967295.0 && kVBase_V * 1e6 < 4294967295.0, "bases token in 32 bits");
template <BasesLayer kLayer>
inline constexpr void (*kBasesToken)() = &bases_token<kLayer, kIBaseToken_uA, kVBaseToken_uV, kPwmPeriodsPerSecond>;

// A physical value -> Q1.31 per unit (COMPILE TIME ONLY).
constexpr fx::q31 amps_pu(double a) { return fx::q31_from_double(a / kIBase_A); }
constexpr fx::q31 volts_pu(double v) { return fx::q31_from_double(v / kVBase_V); }
// Bus voltage in ADC counts (COMPILE TIME ONLY), rounded to nearest.
constexpr std::uint16_t bus_counts(double v) { return static_cast<std::uint16_t>(v / board::bus_V_per_count + 0.5); }

}  // namespace hinf::pu
