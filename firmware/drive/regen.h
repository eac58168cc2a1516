// The regenerative current limit of RUN: as the measured bus rises through the board's band
// (protection.regen_limit_start_V .. regen_limit_full_V) the largest braking current falls from
// i_max to zero, so an overhauling load on a source that cannot take the energy back does not pump
// the bus to the overvoltage trip; motoring current is not limited. One mechanism for every law:
// it acts on the law's voltage request before the drive's voltage limit (drive/law_step.h), as a
// current loop that raises the q voltage along the frame's rotation while the braking current
// exceeds the limit, and tells the law `limited` (its anti-windup; an observer sees the applied
// voltage), so no law carries a special case. The braking current is the measured q current
// against the frame's speed (i_q w_e < 0). Below the band, with the loop's integrator at zero, it
// does not run (the period is bit-identical to a drive without it).
#pragma once

#include <cstdint>

#include "board/board_config.h"
#include "control/pi_law.h"
#include "drive/protections.h"
#include "fixed/q.h"
#include "foc/transforms.h"
#include "units/per_unit.h"

namespace hinf::drive {

inline constexpr std::uint16_t kRegenStart_counts = pu::bus_counts(board::regen_limit_start_V);
inline constexpr std::uint16_t kRegenFull_counts = pu::bus_counts(board::regen_limit_full_V);
static_assert(kRegenStart_counts < kRegenFull_counts && kRegenFull_counts < kBusOver_counts,
              "regen band: start < full < the overvoltage trip, in bus ADC counts");
// Braking-current limit per bus count inside the band, Q1.31 pu (i_max / band width, truncated).
inline constexpr fx::q31 kRegenStep_pu =
    static_cast<fx::q31>(pu::amps_pu(board::i_max_A) / static_cast<std::int32_t>(kRegenFull_counts - kRegenStart_counts));

// The largest braking current at bus reading v (counts): i_max up to the band's start, zero from
// its end, linear between (a step per count). Q1.31 pu; exact (|result| <= i_max_pu).
constexpr fx::q31 regen_limit_pu(std::uint16_t v_counts) {
  return v_counts >= kRegenFull_counts ? 0
         : v_counts <= kRegenStart_counts ? pu::amps_pu(board::i_max_A)
                                          : static_cast<fx::q31>(kRegenFull_counts - v_counts) * kRegenStep_pu;
}

// The limit a law holds in its own current limit (Law::kLimitsBraking, drive/law_step.h): as
// regen_limit_pu, and beyond the band's end the same slope continues below zero, down to -i_max:
// a small motoring current there, so what an estimated frame's error leaves of braking cannot
// keep charging the bus. Q1.31 pu; exact (|result| <= i_max_pu).
constexpr fx::q31 regen_brake_max_pu(std::uint16_t v_counts) {
  if (v_counts <= kRegenFull_counts) return regen_limit_pu(v_counts);
  const std::int64_t b = -std::int64_t{v_counts - kRegenFull_counts} * kRegenStep_pu;
  return b < -std::int64_t{pu::amps_pu(board::i_max_A)} ? -pu::amps_pu(board::i_max_A) : static_cast<fx::q31>(b);
}

// regen_brake_max_pu out of line, for the ISR's RUN stage (drive/law_step.h): the band is rare,
// so its arithmetic stays out of the ISR's CCM code. CALLED IN INTERRUPT CONTEXT (cold).
[[gnu::noinline, gnu::cold]] inline fx::q31 regen_brake_limit(std::uint16_t v_counts) {
  return regen_brake_max_pu(v_counts);
}

// Whether the limiter runs this period: the bus inside or above the band, or its integrator not
// yet back at zero.
[[gnu::always_inline]] inline bool regen_active(std::uint16_t v_counts, std::int64_t x) {
  return v_counts > kRegenStart_counts || x != 0;
}

// One period of the limiter: e = braking current - limit (Q1.31 pu, saturated); x += ki e,
// clamped to [0, 1 pu] (Q1.47 like the pi law's integrators: its current-loop gains, tuned on the
// compiled-in motor); c = kp e + x; if c > 0 the q voltage is raised by c along the frame's
// rotation (saturates) and true is returned (the request was limited). x leaks back to zero
// while the braking current stays below the limit. Q1.31 V pu; rounds to nearest.
// CALLED IN INTERRUPT CONTEXT (cold: only with the bus in the band).
[[gnu::noinline, gnu::cold]] inline bool regen_limit(std::int64_t& x, std::uint16_t v_counts, fx::q31 i_q_pu,
                                                     std::int32_t w_e_Q16_radps, foc::DQ& v_pu) {
  const bool fwd = w_e_Q16_radps >= 0;
  const std::int64_t brake = fwd ? -std::int64_t{i_q_pu} : std::int64_t{i_q_pu};
  const fx::q31 e = fx::sat_q31(brake - regen_limit_pu(v_counts));
  const std::int64_t xn = ctl::pi_detail::integrate(x, e, ctl::pi_detail::kKiC);
  x = xn > 0 ? xn : 0;
  // kp e in int64 (|e m| < 2^62: no saturation before the sum)
  const std::int64_t c = fx::rshift_round(std::int64_t{e} * ctl::pi_detail::kKpC.m, ctl::pi_detail::kKpC.shift) +
                         ctl::pi_detail::integ_q31(x);
  if (c <= 0) return false;
  const fx::q31 cq = fx::sat_q31(c);
  v_pu.q = fwd ? fx::add_sat(v_pu.q, cq) : fx::sub_sat(v_pu.q, cq);
  return true;
}

}  // namespace hinf::drive
