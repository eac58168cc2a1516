// The measure stage: the period's raw inputs -> per-unit currents and bus voltage (calibrated
// offsets), the encoder angle and its speed filter, into one Sample (and the record's measured
// part, the source of the fault snapshot).
#pragma once

#include <cstdint>

#include "board/board_config.h"
#include "control/feedforward.h"
#include "drive/drive.h"
#include "fixed/angle.h"
#include "fixed/q.h"
#include "motor/motor_config.h"
#include "units/per_unit.h"

namespace hinf::drive {

// What the HAL glue reads at the start of the period (hardware-free copies of the HAL's values).
struct Inputs {
  std::uint16_t i_counts[3];   // injected ADC results of phases a, b, c (right-aligned counts)
  std::uint16_t v_bus_counts;  // injected ADC result of the bus divider
  fx::angle_q32 sensor_q32;    // encoder angle (read for angle source `true` only, else 0)
  std::uint16_t arr_ticks;     // PWM auto-reload value (the compare values' full scale)
};

struct Sample {
  std::uint16_t i_counts[3];    // raw, as read (the offset calibration sums them)
  fx::q31 i_a_pu, i_b_pu, i_c_pu;  // phase currents after the offset, Q1.31 pu
  std::uint16_t v_bus_counts;   // masked to the ADC width
  fx::q31 v_bus_pu;             // Q1.31 pu
  fx::angle_q32 sensor_q32;     // encoder angle (0 when sensorless)
};

namespace measure_detail {
constexpr double kTwoPi = 6.283185307179586476925286766559;
// Speed from the encoder: one angle LSB per period -> Q16 rad/s (mechanical).
constexpr ctl::CoefBuild kDthetaToOmegaB = ctl::make_coef(kTwoPi * board::f_pwm_Hz / 4294967296.0 / motor::pole_pairs * 65536.0);
static_assert(kDthetaToOmegaB.ok, "encoder speed coefficient fits");
constexpr ctl::Coef kDthetaToOmega = kDthetaToOmegaB.c;
// Low-pass of the encoder speed, 1.5 kHz (ten times the speed loop's bandwidth, control/pi_law.h):
// alpha = Ts / (Ts + 1/(2 pi 1500)), Q1.31.
constexpr fx::q31 kOmegaAlpha = fx::q31_from_double((1.0 / board::f_pwm_Hz) / (1.0 / board::f_pwm_Hz + 1.0 / (kTwoPi * 1500.0)));
static_assert(kOmegaAlpha > 0 && kOmegaAlpha < fx::kQ31Half, "speed filter coefficient in (0, 1/2)");
static_assert(ctl::coef_value(kDthetaToOmega) < 2.2, "|w_raw| < 2^31 * 2.2 < 2^32.3 keeps dw * alpha in int64");
}  // namespace measure_detail

// ADC counts -> Q1.31 pu: a shift, minus the calibrated offset (exact: raw and offset both lie
// in [0, 2^31 - 2^(31-bits)], a count is masked to the ADC width, so neither the shift nor the
// difference can overflow). Encoder speed (angle source `true`): w += alpha (w_raw - w), w_raw =
// dtheta * c (Q16 rad/s, |w_raw| < 2^32.1 unsaturated): the difference (< 2^32.6) times alpha
// (< 2^30) is exact in int64; rounds to nearest; one saturation at the end.
// CALLED IN INTERRUPT CONTEXT.
[[gnu::always_inline]] inline Sample measure(IsrState& st, const Config& cfg, const Inputs& in, PeriodRecord::Measured& out) {
  using namespace measure_detail;
  constexpr std::uint32_t kMask = board::adc_full_scale_counts;
  constexpr unsigned kShift = pu::kAdcToQ31Shift;
  Sample s;
  s.i_counts[0] = in.i_counts[0];
  s.i_counts[1] = in.i_counts[1];
  s.i_counts[2] = in.i_counts[2];
  s.i_a_pu = static_cast<fx::q31>((in.i_counts[0] & kMask) << kShift) - st.offset_pu[0];
  s.i_b_pu = static_cast<fx::q31>((in.i_counts[1] & kMask) << kShift) - st.offset_pu[1];
  s.i_c_pu = static_cast<fx::q31>((in.i_counts[2] & kMask) << kShift) - st.offset_pu[2];
  s.v_bus_counts = static_cast<std::uint16_t>(in.v_bus_counts & kMask);
  s.v_bus_pu = static_cast<fx::q31>(std::uint32_t{s.v_bus_counts} << kShift);
  s.sensor_q32 = in.sensor_q32;
  out.i_pu[0] = s.i_a_pu;
  out.i_pu[1] = s.i_b_pu;
  out.i_pu[2] = s.i_c_pu;
  out.v_bus_counts = s.v_bus_counts;
  if (cfg.angle == AngleSource::sensor && st.have_theta) {
    const std::int64_t w_raw = fx::rshift_round(std::int64_t{fx::angle_diff(in.sensor_q32, st.theta_prev_q32)} * kDthetaToOmega.m,
                                                kDthetaToOmega.shift);
    const std::int64_t dw = w_raw - st.omega_hat_Q16_radps;
    st.omega_hat_Q16_radps = fx::sat_q31(st.omega_hat_Q16_radps + fx::rshift_round(dw * kOmegaAlpha, 31U));
  }
  st.theta_prev_q32 = in.sensor_q32;
  st.have_theta = true;
  return s;
}

}  // namespace hinf::drive
