// Motor identification, the ISR's side of the exchange (the excitation and the sums it
// accumulates; firmware/drive/ident.h runs it, firmware/app/identify.cpp decides every step and
// computes the results in the main loop).
//
// Protocol (single core, the ISR preempts the main loop): the main loop writes `cmd` only while
// `done_seq == cmd_seq` (the ISR has finished the previous window or has not started), then
// publishes `cmd_seq + 1` with a release store. The ISR copies the command at its next period,
// settles, sums the window, writes `sums` and then stores `done_seq = cmd_seq` (release); the
// main loop reads `sums` after an acquire load of done_seq. Between windows the ISR holds the
// last command's excitation, so consecutive windows continue without a gap.
#pragma once

#include <atomic>
#include <cstdint>

#include "control/feedforward.h"
#include "fixed/angle.h"
#include "fixed/q.h"
#include "foc/transforms.h"

namespace hinf::drive {

enum class IdentMode : std::uint8_t {
  voltage = 0U,  // DC voltage request in the frame theta = 0, plus a zero-mean dither
  inject = 1U,   // voltage + a square wave of +-inj_pu on one axis (half period 2^inj_half_log2)
  spin = 2U,     // current loop on i_ref along the d axis of a frame turning at a ramped speed
};

struct IdentCmd {
  IdentMode mode = IdentMode::voltage;
  foc::DQ v_pu{0, 0};          // voltage, inject: the DC request (Q1.31 pu); spin (first): the d integrator's start
  fx::q31 dither_pu = 0;       // voltage, inject: step of the 16-period zero-mean sawtooth on v_d
  fx::q31 inj_pu = 0;          // inject: square-wave amplitude
  std::uint8_t inj_axis = 0U;  // inject: 0 = d, 1 = q
  std::uint8_t inj_half_log2 = 2U;
  fx::q31 i_ref_pu = 0;              // spin: d current (q: 0)
  ctl::Coef kp{0, 1U}, ki_ts16{0, 1U};  // spin: PI gains, pu V / pu A; ki Ts times 2^16 (Q1.47 integrator)
  ctl::Coef ff_q{0, 1U};             // spin: v_q feedforward per frame step (angle_q32 units per period): w (phi + L i)
  std::int64_t w_target_Q16 = 0;     // spin: frame speed target, angle_q32 units per period times 2^16 (>= 0)
  std::int64_t accel_Q16 = 0;        // spin: change of the frame speed per period (same units, > 0)
  std::uint32_t settle_periods = 0U;
  std::uint32_t window_periods = 0U;  // periods summed; 0 (spin): until the target speed is reached
};

// The window's sums (int64, no overflow for windows up to 2^16 periods: every term < 2^47).
//   v, i      sum of the limited voltage request and the measured current, d and q (Q1.31 pu)
//   inject:   a = sum s (i_n - i_(n-1)), b = sum s v_(n-2), c = sum s i_(n-1) on the injected axis,
//             s = +-1 the sign of the request v_(n-2) that acted between the two samples
//   spin:     a = sum w (i_d >> 16), b = sum w (i_q >> 16), c = sum w, w2 = sum w^2,
//             w = the frame's angle step per period >> 8 (angle_q32 units / 256)
struct IdentSums {
  std::int64_t v[2] = {0, 0}, i[2] = {0, 0};
  std::int64_t a = 0, b = 0, c = 0, w2 = 0;
  std::uint32_t n = 0U;
};

// What the ISR keeps between periods (ISR-owned).
struct IdentIsr {
  std::uint8_t seq = 0U;  // the command in force
  bool summing = false;   // the window of `seq` is not complete yet
  IdentCmd cmd;
  IdentSums sums;
  std::uint32_t k = 0U;  // periods since the command was taken
  // inject: the last two requests on the injected axis and their signs, the last sample
  fx::q31 v_hist[2] = {0, 0};
  std::int8_t s_hist[2] = {0, 0};
  fx::q31 i_prev = 0;
  // spin: the frame (angle_q32 times 2^16, wraps), its speed, the PI integrators (Q1.47 pu)
  std::uint64_t theta_Q16 = 0U;
  std::int64_t w_Q16 = 0;
  std::int64_t x_d = 0, x_q = 0;
  bool spinning = false;
  bool after_cal = false;  // the offset calibration in progress leads to the ident state, not to align
};

struct Ident {
  IdentCmd cmd;    // main loop -> ISR (see the protocol above)
  IdentSums sums;  // ISR -> main loop
  std::atomic<std::uint8_t> cmd_seq{0U}, done_seq{0U};
  std::atomic<bool> req_start{false};  // `identify`: offset calibration, then the ident state (idle only)
  IdentIsr isr;
};

}  // namespace hinf::drive
