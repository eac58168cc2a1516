// The firmware application: ISR body (ADC -> compare values), drive state machine, protections.
// Written against the HAL contract only (hal/hal.h); the same code runs in the emulator (hal/host)
// and on the MCU. Main loop and command protocol: commands.cpp. Shared state: drive.h.
#include <new>

#include "app/drive.h"
#include "app/motor_ff.h"
#include "app/pi_law.h"
#include "app/scaling.h"
#include "control/feedforward.h"
#include "control/reference.h"
#include "foc/transforms.h"
#include "hal/hal.h"
#include "motor/motor_config.h"

namespace hinf::app {
namespace {

namespace hal = hinf::hal;
using fx::q31;

constexpr double kTwoPi = 6.283185307179586476925286766559;

// ROM reference tables: the paper's (31) in both readings, C^2-blended (20 ms blends).
constexpr auto kPaperRpm = ctl::build_paper31<kPwmPeriodsPerSecond>(ctl::SpeedUnit::rpm);
constexpr auto kPaperRad = ctl::build_paper31<kPwmPeriodsPerSecond>(ctl::SpeedUnit::rad_s);
static_assert(kPaperRpm.ok && kPaperRad.ok, "paper profile (31) blends at this PWM rate");
static_assert(kRunStartPeriod == static_cast<std::uint32_t>(0.3 * board::f_pwm_Hz + 0.5), "RUN starts at 0.3 s");
static_assert(kAlignRampPeriods == static_cast<std::uint32_t>(0.05 * board::f_pwm_Hz + 0.5), "align ramp 50 ms");
static_assert((1U << kOffsetLog2Periods) < kRunStartPeriod, "offset calibration ends before the alignment ends");

Drive g_drive;
PiLaw g_pi;

// Voltage limit: 0.57 v_bus (0.987 of the linear SVPWM range v_bus / sqrt(3)).
constexpr q31 kVmaxPerBus = fx::q31_from_double(0.57);
// Alignment current ramp per period (Q1.31 pu).
constexpr q31 kIdAlign_pu = amps_pu(kAlignCurrent_A);
constexpr q31 kIdAlignStep_pu = kIdAlign_pu / static_cast<q31>(kAlignRampPeriods);
// Speed from the encoder: one angle LSB per period -> Q16 rad/s (mechanical).
constexpr ctl::Coef kDthetaToOmega = ctl::make_coef(kTwoPi * board::f_pwm_Hz / 4294967296.0 / motor::pole_pairs * 65536.0).c;
// Low-pass of the encoder speed, 1.5 kHz: alpha = Ts / (Ts + 1/(2 pi 1500)), Q1.31.
constexpr q31 kOmegaAlpha = fx::q31_from_double((1.0 / board::f_pwm_Hz) / (1.0 / board::f_pwm_Hz + 1.0 / (kTwoPi * 1500.0)));
static_assert(kOmegaAlpha > 0 && kOmegaAlpha < fx::kQ31Half, "speed filter coefficient in (0, 1/2)");
static_assert(ctl::coef_value(kDthetaToOmega) < 2.2, "|w_raw| < 2^31 * 2.2 < 2^32.3 keeps dw * alpha in int64");
// Computation-delay advance: 1.5 Ts of the electrical speed, Q16 rad/s -> angle_q32.
constexpr ctl::Coef kAdvance = ctl::make_coef(1.5 / board::f_pwm_Hz * 4294967296.0 / kTwoPi / 65536.0).c;
// Probe units.
constexpr ctl::Coef kPuToMicroamp = ctl::make_coef(kIBase_A * 1e6 / 2147483648.0).c;
constexpr ctl::Coef kPuToMillivolt = ctl::make_coef(kVBase_V * 1e3 / 2147483648.0).c;
constexpr ctl::Coef kQ16ToMilli = ctl::make_coef(1000.0 / 65536.0).c;
static_assert(ctl::make_coef(kTwoPi * board::f_pwm_Hz / 4294967296.0 / motor::pole_pairs * 65536.0).ok &&
                  ctl::make_coef(1.5 / board::f_pwm_Hz * 4294967296.0 / kTwoPi / 65536.0).ok,
              "speed and advance coefficients fit");

// Everything the probes publish, latched through the period.
struct Probes {
  fx::angle_q32 theta = 0U;
  std::int32_t w_ref = 0;
  q31 i_ref = 0, i_d = 0, i_q = 0, v_d = 0, v_q = 0, iq_cmd = 0;
};

// x * c for a coefficient |c| < 1: round(x m / 2^shift), cannot overflow (no saturation).
// CALLED IN INTERRUPT CONTEXT.
template <const ctl::Coef& C>
std::int32_t to_unit(std::int32_t x) {
  static_assert(C.shift > 30U && C.m < (1 << 30) && C.m > -(1 << 30), "|coefficient| < 1");
  return static_cast<std::int32_t>(fx::rshift_round(std::int64_t{x} * C.m, C.shift));
}

// CALLED IN INTERRUPT CONTEXT.
void publish(const Drive& d, const Probes& p) {
  hal::probe(hal::Probe::theta_hat_q32, static_cast<std::int32_t>(p.theta));
  hal::probe(hal::Probe::omega_ref_mrad_s, to_unit<kQ16ToMilli>(p.w_ref));
  hal::probe(hal::Probe::i_ref_uA, to_unit<kPuToMicroamp>(p.i_ref));
  hal::probe(hal::Probe::i_d_uA, to_unit<kPuToMicroamp>(p.i_d));
  hal::probe(hal::Probe::i_q_uA, to_unit<kPuToMicroamp>(p.i_q));
  hal::probe(hal::Probe::v_d_mV, to_unit<kPuToMillivolt>(p.v_d));
  hal::probe(hal::Probe::v_q_mV, to_unit<kPuToMillivolt>(p.v_q));
  hal::probe(hal::Probe::omega_hat_mrad_s, to_unit<kQ16ToMilli>(d.omega_hat_Q16_radps));
  hal::probe(hal::Probe::drive_state, static_cast<std::int32_t>(d.state));
  hal::probe(hal::Probe::user0, to_unit<kPuToMicroamp>(p.iq_cmd));  // q current command (align: d), uA
}

// Zero voltage: every leg at 50 % duty. CALLED IN INTERRUPT CONTEXT.
void write_zero_vector() {
  const std::uint16_t mid = static_cast<std::uint16_t>((hal::pwm_arr_ticks() + 1U) / 2U);
  hal::pwm_write_compare(hal::PwmCompare{mid, mid, mid});
}

// Gates off FIRST, then the state and the fault code. CALLED IN INTERRUPT CONTEXT.
void enter_fault(Drive& d, FaultCode f) {
  hal::gates_disable();
  write_zero_vector();
  d.state = DriveState::fault;
  d.k_state = 0U;
  d.fault.store(static_cast<std::uint8_t>(f), std::memory_order_release);
  d.state_published.store(static_cast<std::uint8_t>(d.state), std::memory_order_release);
}

void enter(Drive& d, DriveState s) {
  d.state = s;
  d.k_state = 0U;
  d.state_published.store(static_cast<std::uint8_t>(s), std::memory_order_release);
}

// Voltage (dq, pu) -> compare values, frame at sin/cos sc. v_bus_counts >= kBusUnder_counts > 16
// (checked before), so the reciprocal 2^31 / counts is in range. CALLED IN INTERRUPT CONTEXT.
void modulate(foc::DQ v_pu, fx::SinCos sc, std::uint16_t v_bus_counts) {
  const foc::AlphaBeta ab = foc::inv_park(v_pu, sc);
  // v / v_bus = v_pu * 2^bits / counts = (v_pu * (2^31 / counts)) >> (31 - bits). One UDIV.
  const std::uint32_t r = 0x80000000U / v_bus_counts;
  const foc::AlphaBeta n{fx::acc_to_q31(std::int64_t{ab.alpha} * r, kAdcToQ31Shift),
                         fx::acc_to_q31(std::int64_t{ab.beta} * r, kAdcToQ31Shift)};
  const foc::SvpwmOut s = foc::svpwm(n, hal::pwm_arr_ticks());
  hal::pwm_write_compare(hal::PwmCompare{s.compare.a, s.compare.b, s.compare.c});
}

}  // namespace

Drive& drive() { return g_drive; }

ctl::RefProfile slot_profile(std::uint8_t slot) {
  switch (slot) {
    case kSlotPaperRpm: return kPaperRpm.profile();
    case kSlotPaperRad: return kPaperRad.profile();
    case kSlotPlan0: return g_drive.plan[0].profile();
    default: return g_drive.plan[1].profile();
  }
}

// CALLED IN INTERRUPT CONTEXT (and from the main loop with its own cursor).
ctl::RefSample slot_sample(std::uint8_t slot, std::uint32_t n, ctl::RefCursor& cursor) {
  const ctl::RefSample r = ctl::ref_eval(slot_profile(slot), n, cursor);
  if (slot >= kSlotPlan0 || g_drive.scale_Q24[slot] == (1 << 24)) return r;  // scale 1.0: exact, skipped
  return ctl::ref_scale(r, g_drive.scale_Q24[slot]);
}

void init() {
  hal::gates_disable();
  g_drive.~Drive();
  new (&g_drive) Drive{};
  g_pi.reset();
  write_zero_vector();
  poll_commands();
}

void background() {
  poll_commands();
  report_events();
}

// CALLED IN INTERRUPT CONTEXT: once per PWM period, end of the injected conversion.
// Never blocks; no division except the one 32-bit bus reciprocal (UDIV on Cortex-M4).
void isr_adc_eoc() {
  Drive& d = g_drive;
  Probes pr;
  const hal::AdcInjected adc = hal::adc_read_injected();
  // ADC counts -> Q1.31 pu: a shift, minus the calibrated offset (saturating).
  // (masked to the ADC width: a count can never exceed full scale, so the shift cannot overflow)
  constexpr std::uint32_t kMask = board::adc_full_scale_counts;
  const q31 raw[3] = {static_cast<q31>((adc.i_a_counts & kMask) << kAdcToQ31Shift),
                      static_cast<q31>((adc.i_b_counts & kMask) << kAdcToQ31Shift),
                      static_cast<q31>((adc.i_c_counts & kMask) << kAdcToQ31Shift)};
  // raw and offset both lie in [0, 2^31 - 2^(31-bits)]: the difference cannot overflow (exact).
  const q31 ia = raw[0] - d.offset_pu[0], ib = raw[1] - d.offset_pu[1], ic = raw[2] - d.offset_pu[2];
  const auto vb = static_cast<std::uint16_t>(adc.v_bus_counts & kMask);
  const q31 v_bus_pu = static_cast<q31>(std::uint32_t{vb} << kAdcToQ31Shift);

  // Encoder angle and speed (angle source `true`).
  const fx::angle_q32 theta_s = hal::position_sensor_q32();
  if (d.have_theta) {
    // w += alpha (w_raw - w), w_raw = dtheta * c (Q16 rad/s, |w_raw| < 2^32.1 unsaturated): the
    // difference (< 2^32.6) times alpha (< 2^30) is exact in int64; one saturation at the end.
    // Rounds to nearest.
    const std::int64_t w_raw = fx::rshift_round(std::int64_t{fx::angle_diff(theta_s, d.theta_prev_q32)} * kDthetaToOmega.m,
                                                kDthetaToOmega.shift);
    const std::int64_t dw = w_raw - d.omega_hat_Q16_radps;
    d.omega_hat_Q16_radps = fx::sat_q31(d.omega_hat_Q16_radps + fx::rshift_round(dw * kOmegaAlpha, 31U));
  }
  d.theta_prev_q32 = theta_s;
  d.have_theta = true;

  // Protections: gates off first, then the fault code (enter_fault).
  const bool active = d.state == DriveState::offset_cal || d.state == DriveState::align || d.state == DriveState::run;
  if (d.state != DriveState::fault) {
    FaultCode f = FaultCode::none;
    // (before the offset calibration, the currents use the nominal zero of the board file)
    if (hal::break_latched()) {
      f = FaultCode::break_input;
    } else if (ia > kSwOvercurrent_pu || ia < -kSwOvercurrent_pu || ib > kSwOvercurrent_pu || ib < -kSwOvercurrent_pu ||
               ic > kSwOvercurrent_pu || ic < -kSwOvercurrent_pu) {
      f = FaultCode::overcurrent;
    } else if (vb > kBusOver_counts) {
      f = FaultCode::bus_overvoltage;
    } else if (active && vb < kBusUnder_counts) {
      f = FaultCode::bus_undervoltage;
    }
    if (f != FaultCode::none) enter_fault(d, f);
  }

  // Requests from the main loop.
  // (load + store, no read-modify-write: the main loop cannot run while the ISR does)
  // Single core: the main loop's stores are visible to the ISR in program order; a compiler
  // fence gives the acquire ordering without a DMB.
  auto take = [](std::atomic<bool>& flag) {
    if (!flag.load(std::memory_order_relaxed)) return false;
    std::atomic_signal_fence(std::memory_order_acquire);
    flag.store(false, std::memory_order_relaxed);
    return true;
  };
  if (take(d.req_stop) && d.state != DriveState::fault && d.state != DriveState::idle) {
    hal::gates_disable();
    enter(d, DriveState::stop);
  }
  if (take(d.req_clear) && d.state == DriveState::fault) {
    hal::break_clear();
    d.fault.store(0U, std::memory_order_release);
    enter(d, DriveState::idle);
  }
  if (take(d.req_start) && d.state == DriveState::idle) {
    if (vb < kBusUnder_counts) {
      enter_fault(d, FaultCode::bus_undervoltage);
    } else {
      d.n = 0U;
      d.off_sum[0] = d.off_sum[1] = d.off_sum[2] = 0U;
      d.cursor = ctl::RefCursor{};
      d.ref_active.store(d.ref_pending.load(std::memory_order_acquire), std::memory_order_release);
      d.profile = slot_profile(d.ref_active.load(std::memory_order_relaxed));
      enter(d, DriveState::offset_cal);
    }
  }

  switch (d.state) {
    case DriveState::idle:
    case DriveState::fault:
      write_zero_vector();
      break;
    case DriveState::stop:
      write_zero_vector();
      if (++d.k_state >= kStopPeriods) enter(d, DriveState::idle);
      break;
    case DriveState::offset_cal: {
      d.off_sum[0] += adc.i_a_counts;
      d.off_sum[1] += adc.i_b_counts;
      d.off_sum[2] += adc.i_c_counts;
      write_zero_vector();
      if (++d.k_state >= (1U << kOffsetLog2Periods)) {
        // mean = sum / 2^8 counts; in pu: mean << shift = sum << (shift - 8). Exact.
        constexpr std::int64_t nominal_sum = static_cast<std::int64_t>(board::current_zero_counts * (1U << kOffsetLog2Periods) + 0.5);
        constexpr std::int64_t tol_sum = std::int64_t{kOffsetTolerance_counts} << kOffsetLog2Periods;
        bool ok = true;
        for (int k = 0; k < 3; ++k) {
          const std::int64_t dev = std::int64_t{d.off_sum[k]} - nominal_sum;
          ok = ok && dev <= tol_sum && dev >= -tol_sum;
          d.offset_pu[k] = static_cast<q31>(d.off_sum[k] << (kAdcToQ31Shift - kOffsetLog2Periods));
        }
        if (!ok) {
          enter_fault(d, FaultCode::offset_out_of_range);
        } else if (!hal::gates_enable()) {
          enter_fault(d, FaultCode::gates_refused);
        } else {
          d.id_align_pu = 0;
          g_pi.reset();
          enter(d, DriveState::align);
        }
      }
      break;
    }
    case DriveState::align: {
      // DC current along theta = 0: ramp to kAlignCurrent_A in 50 ms, hold until 0.3 s.
      d.id_align_pu = d.id_align_pu + kIdAlignStep_pu < kIdAlign_pu ? d.id_align_pu + kIdAlignStep_pu : kIdAlign_pu;
      constexpr fx::SinCos kAxis{0, fx::kQ31Max};  // sin/cos of theta = 0
      const foc::DQ i_dq = foc::park(foc::clarke3(ia, ib, ic), kAxis);
      const foc::DQ v_ff{ctl::apply(d.id_align_pu, kFeedforward.v_per_i), 0};
      const foc::DQ v_req = g_pi.current_step(foc::DQ{d.id_align_pu, 0}, i_dq, v_ff);
      const foc::VoltageLimitOut lim = foc::limit_voltage(v_req, fx::mul_q31(v_bus_pu, kVmaxPerBus));
      g_pi.current_commit(lim.limited);
      modulate(lim.v, kAxis, vb);
      pr = Probes{0U, 0, 0, i_dq.d, i_dq.q, lim.v.d, lim.v.q, d.id_align_pu};
      if (d.n + 1U >= kRunStartPeriod) {
        g_pi.reset();
        enter(d, DriveState::run);
      }
      break;
    }
    case DriveState::run: {
      // Reference double buffer: switch to a published plan once its first period has come.
      const std::uint8_t pend = d.ref_pending.load(std::memory_order_acquire);
      std::uint8_t act = d.ref_active.load(std::memory_order_relaxed);
      if (pend != act && d.n >= slot_profile(pend).seg[0].n_start) {
        act = pend;
        d.ref_active.store(act, std::memory_order_release);
        d.cursor = ctl::RefCursor{};
        d.profile = slot_profile(act);
      }
      ctl::RefSample ref = ctl::ref_eval(d.profile, d.n, d.cursor);
      if (act < kSlotPlan0 && d.scale_Q24[act] != (1 << 24)) ref = ctl::ref_scale(ref, d.scale_Q24[act]);
      const ctl::CurrentRef iref = ctl::current_reference(ref, kFeedforward);
      const fx::angle_q32 th = g_pi.park_angle(theta_s);
      const fx::SinCos sc_park = fx::sincos(th);
      const foc::DQ i_dq = foc::park(foc::clarke3(ia, ib, ic), sc_park);
      const q31 v_max = fx::mul_q31(v_bus_pu, kVmaxPerBus);
      const ctl::LawInput in{i_dq, ref, iref, nullptr, v_max, d.omega_hat_Q16_radps};
      const ctl::LawOutput out = g_pi.step(in);
      const foc::VoltageLimitOut lim = foc::limit_voltage(out.v_pu, v_max);
      g_pi.commit(lim.v, lim.limited);
      // compare values apply from the next update event: advance by 1.5 periods of the speed.
      // The advanced frame is the Park frame rotated by a small angle (the law's correction plus
      // the advance): rotate_small costs a third of a second sincos; beyond 2.8 deg, sincos.
      const std::int64_t adv = std::int64_t{fx::angle_diff(out.theta_q32, th)} + ctl::apply(out.omega_e_Q16_radps, kAdvance);
      const bool small = adv <= fx::kRotateSmallMax && adv >= -fx::kRotateSmallMax;
      modulate(lim.v,
               small ? fx::rotate_small(sc_park, static_cast<std::int32_t>(adv))
                     : fx::sincos(th + static_cast<std::uint32_t>(static_cast<std::uint64_t>(adv))),  // wraps
               vb);
      pr = Probes{th, ref.omega_Q16_radps, iref.i_ref_pu, i_dq.d, i_dq.q, lim.v.d, lim.v.q, g_pi.iq_cmd_pu()};
      break;
    }
  }
  if (d.state != DriveState::idle && d.state != DriveState::fault && d.n != 0xFFFFFFFFU) ++d.n;
  std::atomic_signal_fence(std::memory_order_release);
  d.n_published.store(d.n, std::memory_order_relaxed);
  publish(d, pr);
  telemetry_isr(d.frames, pr.i_d, pr.i_q, pr.v_d, pr.v_q, pr.w_ref, d.omega_hat_Q16_radps, pr.theta, vb,
                static_cast<std::uint8_t>(d.state), d.fault);  // framed telemetry snapshot (frames.h)
}

}  // namespace hinf::app
