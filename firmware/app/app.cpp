// The firmware application: ISR body (ADC -> compare values), drive state machine, protections.
// Written against the HAL contract only (hal/hal.h); the same code runs in the emulator (hal/host)
// and on the MCU. Main loop and command protocol: commands.cpp. Shared state: drive.h.
#include <new>

#include "app/drive.h"
#include "app/motor_ff.h"
#include "app/pi_law.h"
#include "app/protect.h"
#include "app/scaling.h"
#include "app/sync.h"
#include "control/feedforward.h"
#include "control/gain_interp.h"
#include "control/paper_designs.h"
#include "control/paper_law.h"
#include "control/reference.h"
#include "control/robust_law.h"
#include "foc/deadtime.h"
#include "foc/transforms.h"
#include "hal/hal.h"
#include "motor/motor_config.h"
#include "tables/robust_gains.h"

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

// ---- The control laws of RUN (one of them is active: Drive::design) ----
PiLaw g_pi;
// paper: table paper_20k (20 kHz, L = 359 mH), gains prepared for the ISR in the main loop
constexpr ctl::PaperConfig kPaperCfg =
    ctl::make_paper_config(ctl::kPaper20kDesign, ctl::kPaper20kLayout, kIBase_A, kVBase_V, static_cast<double>(kPwmPeriodsPerSecond));
static_assert(kPaperCfg.ok, "paper_20k fits the law's formats at the app's bases and PWM rate");
ctl::PaperLaw<kPaperCfg> g_paper;
ctl::GainBuffer<ctl::kPaperPreparedEntries> g_paper_gains;
// i* (Q1.31 pu) -> the paper table's grid units
constexpr ctl::CoefBuild kPaperGrid = ctl::paper_grid_per_pu(kIBase_A, tables::paper_20k::kGridShift);
static_assert(kPaperGrid.ok, "paper grid coefficient");
// robust: table robust, scheduled on omega* in the main loop
ctl::RobustLaw g_robust;
ctl::GainBuffer<ctl::kRobustWorkWords> g_robust_gains;

// Loss-of-synchronism monitor (app/sync.h) with each design's motor: pi and robust run the
// compiled-in motor (robust.toml's), paper the 359 mH motor of its table. 60 rad/s electrical
// minimum speed: phi w = 1.5 V, well above the residual dead-time error after compensation.
constexpr double kSyncMinSpeed_radps = 60.0;
constexpr SyncCoefs kSyncMotor = make_sync_coefs(motor::R_ohm, motor::L_H, motor::phi_Wb, kIBase_A, kVBase_V, kSyncMinSpeed_radps);
constexpr SyncCoefs kSyncPaper = make_sync_coefs(ctl::kPaper20kDesign.R_ohm, ctl::kPaper20kDesign.L_H,
                                                 ctl::kPaper20kDesign.phi_Wb, kIBase_A, kVBase_V, kSyncMinSpeed_radps);
static_assert(kSyncMotor.ok && kSyncPaper.ok, "sync monitor coefficients fit");
SyncMonitor g_sync;          // MAIN LOOP (sync_background)
foc::DQ g_v_applied{0, 0};  // ISR: the limited voltage of the previous period (applied during this one)
// (the monitor reads the ISR's sample through the protections' consistent copy, protect.h)
std::uint32_t g_sync_seen = 0U;  // MAIN LOOP: sequence number of the last sample judged

// Dead-time compensation of the modulator (foc/deadtime.h): each leg's two switching edges, their
// currents from the interval's mean current and the PWM ripple, a ramp per edge as wide as that
// current is known (measured with `hil run --inverter-record`, tests/ref_law DESIGN_NOTES): 3 mA
// for a law's own prediction (LawOutput::has_i_dt, an observer's: ~1.7 mA rms near zero), 8 mA
// for the current predictor below (2.6 mA rms); the sign model itself is exact beyond 5 mA of
// edge current. The ripple scales with 1/L: the paper design's 359 mH motor has its own
// coefficients (a hundredth of the ripple).
constexpr foc::DeadtimeComp dt_comp(double band_A, double L_H) {
  return foc::make_deadtime_comp(board::dead_time_ticks, band_A / kIBase_A, board::pwm_arr_ticks, board::bus_V_per_count, L_H,
                                 kIBase_A, board::f_timer_Hz);
}
constexpr foc::DeadtimeComp kDeadtimeLaw = dt_comp(0.003, motor::L_H);
constexpr foc::DeadtimeComp kDeadtime = dt_comp(0.008, motor::L_H);
constexpr foc::DeadtimeComp kDeadtimePaper = dt_comp(0.008, ctl::kPaper20kDesign.L_H);
static_assert(kDeadtimeLaw.ok && kDeadtime.ok && kDeadtimePaper.ok, "dead-time compensation coefficients");

// The current predictor of the dead-time compensation (control/feedforward.h predict_current) for
// the compiled-in motor (pi, robust, alignment). The paper design runs on its own 359 mH motor,
// whose current moves by at most ~2 mA in the 1.5 periods (Ts V / L at 12 V): it uses the sampled
// current (no predictor: code and ISR time).
constexpr ctl::CurrentPredictor kDtMotor = ctl::make_current_predictor(kMotorParams, static_cast<double>(kPwmPeriodsPerSecond));
static_assert(kDtMotor.ok, "current predictor coefficients fit");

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
// Computation-delay advance of the inverse Park, in periods from the sample to the middle of the
// interval the compare values act on: update at the peak (board timer.update_event): they act
// from the next sample to the one after, 1.5 Ts; at the valley: from 0.5 to 1.5 Ts, 1.0 Ts.
constexpr double kAdvancePeriods = board::pwm_update_at_peak ? 1.5 : 1.0;
// Q16 rad/s (electrical) -> angle_q32.
constexpr ctl::Coef kAdvance = ctl::make_coef(kAdvancePeriods / board::f_pwm_Hz * 4294967296.0 / kTwoPi / 65536.0).c;
// Probe units.
constexpr ctl::Coef kPuToMicroamp = ctl::make_coef(kIBase_A * 1e6 / 2147483648.0).c;
constexpr ctl::Coef kPuToMillivolt = ctl::make_coef(kVBase_V * 1e3 / 2147483648.0).c;
constexpr ctl::Coef kQ16ToMilli = ctl::make_coef(1000.0 / 65536.0).c;
static_assert(ctl::make_coef(kTwoPi * board::f_pwm_Hz / 4294967296.0 / motor::pole_pairs * 65536.0).ok &&
                  ctl::make_coef(kAdvancePeriods / board::f_pwm_Hz * 4294967296.0 / kTwoPi / 65536.0).ok,
              "speed and advance coefficients fit");

// Everything the probes publish, latched through the period.
struct Probes {
  fx::angle_q32 theta = 0U;
  std::int32_t w_ref = 0;
  q31 i_ref = 0, i_d = 0, i_q = 0, v_d = 0, v_q = 0, iq_cmd = 0;
  std::int32_t w_hat = 0;  // speed of the control frame (mechanical Q16 rad/s): encoder or estimate
  bool limited = false;    // the voltage request was limited this period (RUN)
};

// x * c for a coefficient |c| < 1: round(x m / 2^shift), cannot overflow (no saturation).
// CALLED IN INTERRUPT CONTEXT.
template <const ctl::Coef& C>
std::int32_t to_unit(std::int32_t x) {
  static_assert(C.shift > 30U && C.m < (1 << 30) && C.m > -(1 << 30), "|coefficient| < 1");
  return static_cast<std::int32_t>(fx::rshift_round(std::int64_t{x} * C.m, C.shift));
}

// Every period: the channels the emulator's metrics and the tests read (frame angle, speed and
// current references, state, voltage-limit flag). Round robin, one per period: the diagnostic
// channels (d/q currents and voltages, speed estimate, user0), each refreshed every 6 periods
// (0.3 ms at 20 kHz; the framed telemetry carries them at any rate). Saves ~100 instructions a
// period against publishing all eleven. CALLED IN INTERRUPT CONTEXT.
void publish(Drive& d, const Probes& p) {
  hal::probe(hal::Probe::theta_hat_q32, static_cast<std::int32_t>(p.theta));
  hal::probe(hal::Probe::omega_ref_mrad_s, to_unit<kQ16ToMilli>(p.w_ref));
  hal::probe(hal::Probe::i_ref_uA, to_unit<kPuToMicroamp>(p.i_ref));
  hal::probe(hal::Probe::drive_state, static_cast<std::int32_t>(d.state));
  hal::probe(hal::Probe::user1, p.limited ? 1 : 0);  // voltage limit active (0/1)
  switch (d.probe_rr) {
    case 0U: hal::probe(hal::Probe::i_d_uA, to_unit<kPuToMicroamp>(p.i_d)); break;
    case 1U: hal::probe(hal::Probe::i_q_uA, to_unit<kPuToMicroamp>(p.i_q)); break;
    case 2U: hal::probe(hal::Probe::v_d_mV, to_unit<kPuToMillivolt>(p.v_d)); break;
    case 3U: hal::probe(hal::Probe::v_q_mV, to_unit<kPuToMillivolt>(p.v_q)); break;
    case 4U: hal::probe(hal::Probe::omega_hat_mrad_s, to_unit<kQ16ToMilli>(p.w_hat)); break;
    default: hal::probe(hal::Probe::user0, to_unit<kPuToMicroamp>(p.iq_cmd)); break;  // q current command (align: d), uA
  }
  d.probe_rr = d.probe_rr >= 5U ? 0U : static_cast<std::uint8_t>(d.probe_rr + 1U);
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
  protect_isr_latch(d, f);  // snapshot after the gates are off, before the code is published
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

// Voltage (dq, pu) -> compare values, frame at sin/cos sc; i_dt_pu: the current the dead-time
// compensation assumes (dq, same frame), dtc its motor's coefficients. v_bus_counts >=
// kBusUnder_counts > 16 (checked before), so the reciprocal 2^31 / counts is in range. CALLED IN
// INTERRUPT CONTEXT.
void modulate(foc::DQ v_pu, fx::SinCos sc, std::uint16_t v_bus_counts, foc::DQ i_dt_pu, const foc::DeadtimeComp& dtc) {
  const foc::AlphaBeta ab = foc::inv_park(v_pu, sc);
  // v / v_bus = v_pu * 2^bits / counts = (v_pu * (2^31 / counts)) >> (31 - bits). One UDIV.
  // (r < 2^31 / 16 fits int32: 32 x 32 multiplies, pin32 as in foc::park)
  const auto r = static_cast<std::int32_t>(0x80000000U / v_bus_counts);
  const foc::AlphaBeta n{fx::acc_to_q31(std::int64_t{fx::pin32(ab.alpha)} * r, kAdcToQ31Shift),
                         fx::acc_to_q31(std::int64_t{fx::pin32(ab.beta)} * r, kAdcToQ31Shift)};
  const std::uint16_t arr = hal::pwm_arr_ticks();
  const foc::SvpwmOut s = foc::svpwm(n, arr);
  foc::Compare3 c = g_drive.deadtime_comp ? foc::deadtime_compensate(s.compare, i_dt_pu, sc, dtc, arr, v_bus_counts) : s.compare;
  if (g_drive.deadzone_Q16_counts != 0) {
    // dz / v_bus * arr in ticks: dz_Q16 * r / 2^15 = dz / counts in Q32 (truncated; dz_Q16 < 2^24
    // (<= 2 V), r < 2^27: < 2^51), times arr (< 2^16) and rounded from Q32; at most 2^13 ticks.
    const std::int64_t ratio_Q32 = (std::int64_t{g_drive.deadzone_Q16_counts} * r) >> 15U;  // both >= 0
    const std::int64_t t = fx::rshift_round(ratio_Q32 * arr, 32U);
    c = foc::deadzone_compensate(s.compare, c, t > 8192 ? 8192 : static_cast<std::int32_t>(t), arr);
  }
  hal::pwm_write_compare(hal::PwmCompare{c.a, c.b, c.c});
}


// MAIN LOOP: interpolates the active design's gains at this period's scheduling variable into
// the buffer the ISR does not read, then publishes it (control/gain_interp.h).
// The buffer already holds the gains of an unchanged scheduling value: nothing to do (the ISR
// keeps reading the same, complete buffer). Exact comparison, so the result is identical.
std::int32_t g_sched_paper_x = INT32_MIN, g_sched_robust_w = INT32_MIN;  // MAIN LOOP

// (cold: main-loop code, compiled for size like the other main-loop sources on the MCU)
[[gnu::cold]] void schedule_gains(Design des) {
  const Drive& d = g_drive;
  if (des == Design::paper || des == Design::paper_without_hinf) {
    std::int32_t interp[tables::paper_20k::kEntryCount];
    const q31 i_pu = d.i_ref_published_pu.load(std::memory_order_relaxed);
    const std::int32_t x = ctl::apply(i_pu, kPaperGrid.c) ^ (des == Design::paper_without_hinf ? 1 : 0);  // (design in bit 0)
    if (x == g_sched_paper_x) return;
    g_sched_paper_x = x;
    ctl::gain_interp(tables::paper_20k::kTable, ctl::apply(i_pu, kPaperGrid.c), interp);
    std::int32_t* out = g_paper_gains.begin_write();
    ctl::paper_prepare_gains(kPaperCfg, interp, out);
    if (des == Design::paper_without_hinf) {  // u = -Ku xi = 0: the Ku rows (the last 6 entries)
      for (unsigned e = ctl::kPaperPreparedEntries - 6U; e < ctl::kPaperPreparedEntries; ++e) out[e] = 0;
    }
    g_paper_gains.publish();
  } else if (des == Design::robust) {
    const std::int32_t w = d.omega_ref_published_Q16.load(std::memory_order_relaxed);
    if (w == g_sched_robust_w) return;
    g_sched_robust_w = w;
    ctl::robust_schedule(w, g_robust_gains.begin_write());
    g_robust_gains.publish();
  }
}

// MAIN LOOP: the loss-of-synchronism monitor (app/sync.h) on the ISR's latest RUN sample; a
// trip is posted to the ISR, which turns the gates off at its next period (protect_post).
[[gnu::cold]] void sync_background(const Drive& d) {
  ProtectSample s;
  std::uint32_t seq = 0U;
  if (!protect_read_sample(d, s, seq)) return;  // the ISR kept writing: next time
  if (d.angle != AngleSource::estimated || static_cast<DriveState>(s.state) != DriveState::run) {
    g_sync.reset();
    g_sync_seen = seq;
    return;
  }
  if (seq == g_sync_seen) return;
  const std::uint32_t dn = seq - g_sync_seen;
  g_sync_seen = seq;
  const SyncCoefs& c = d.design == Design::paper || d.design == Design::paper_without_hinf ? kSyncPaper : kSyncMotor;
  if (g_sync.step(s.v_prev_pu, s.i_frame_pu, s.w_frame_Q16, c, dn)) protect_post(d, FaultCode::loss_of_sync, 0);
}

// Resets the active law at ALIGN -> RUN. CALLED IN INTERRUPT CONTEXT.
void reset_law(const Drive& d) {
  g_pi.reset();
  g_paper.reset();
  g_paper.set_angle_source(d.angle == AngleSource::sensor ? ctl::PaperAngleSource::sensor : ctl::PaperAngleSource::estimated);
  g_robust.reset();
  g_v_applied = foc::DQ{0, 0};
}

}  // namespace

namespace run {
// Law::kStepKeepsParkFrame (when declared): step's theta_q32 always equals park_angle's.
template <class Law>
constexpr auto keeps_park_frame(int) -> decltype(Law::kStepKeepsParkFrame) { return Law::kStepKeepsParkFrame; }
template <class Law>
constexpr bool keeps_park_frame(long) { return false; }

// What one RUN period of a law leaves for the probes and the sync monitor.
struct RunResult {
  fx::angle_q32 theta;
  foc::DQ i_dq, v;
  std::int32_t omega_e_Q16;
  bool limited;
};

// One RUN period of any law of control/law.h (static dispatch: the caller's switch picks Law).
// CALLED IN INTERRUPT CONTEXT.
// The current the dead-time compensation assumes: predicted with P, or the sample (P null).
// CALLED IN INTERRUPT CONTEXT.
template <const ctl::CurrentPredictor* P>
foc::DQ dt_current(foc::DQ i_dq, foc::DQ v_next, std::int32_t w) {
  if constexpr (P != nullptr) {
    return ctl::predict_current<*P>(i_dq, g_v_applied, v_next, w);
  } else {
    (void)v_next;
    (void)w;
    return i_dq;
  }
}

// run_law: not inlined into isr_adc_eoc and outside the anonymous namespace on purpose: the laws'
// code runs from flash (ART accelerator) and the ISR body from CCM SRAM
// (hal/stm32g4/stm32g431xb.ld). run_law_body, the same code inlined into isr_adc_eoc (so in CCM),
// is what the robust design calls: its law step and commit are out-of-line functions of
// robust_law.cpp anyway (flash), and the call, its 11 arguments and the returned RunResult cost
// ~40 instructions of the robust ISR (isr_icount), which is the design with the least margin.
// P: the dead-time compensation's current predictor (dt_current).
template <class Law, const ctl::CurrentPredictor* P>
[[gnu::always_inline]] inline RunResult run_law_body(Law& law, const std::int32_t* gains, const ctl::RefSample& ref, const ctl::CurrentRef& iref,
                  fx::angle_q32 theta_s, q31 ia, q31 ib, q31 ic, q31 v_bus_pu, std::uint16_t vb, std::int32_t omega_meas) {
  const fx::angle_q32 th = law.park_angle(theta_s);
  const fx::SinCos sc_park = fx::sincos(th);
  const foc::DQ i_dq = foc::park(foc::clarke3(ia, ib, ic), sc_park);
  const q31 v_max = fx::mul_q31(v_bus_pu, kVmaxPerBus);
  const ctl::LawInput in{i_dq, ref, iref, gains, v_max, omega_meas};
  const ctl::LawOutput out = law.step(in);
  const foc::VoltageLimitOut lim = foc::limit_voltage(out.v_pu, v_max);
  // compare values apply from the next update event: advance by kAdvancePeriods of the speed.
  // The advanced frame is the Park frame rotated by a small angle (the law's correction plus
  // the advance): rotate_small costs a third of a second sincos; beyond 2.8 deg, sincos.
  // (a law whose step keeps the Park frame, Law::kStepKeepsParkFrame, adds angle_diff = 0)
  std::int64_t adv = ctl::apply(out.omega_e_Q16_radps, kAdvance);
  if constexpr (!keeps_park_frame<Law>(0)) adv += fx::angle_diff(out.theta_q32, th);
  const bool small = adv <= fx::kRotateSmallMax && adv >= -fx::kRotateSmallMax;
  modulate(lim.v,
           small ? fx::rotate_small(sc_park, static_cast<std::int32_t>(adv))
                 : fx::sincos(th + static_cast<std::uint32_t>(static_cast<std::uint64_t>(adv))),  // wraps
           vb, out.has_i_dt ? out.i_dt_pu : dt_current<P>(i_dq, lim.v, ref.omega_Q16_radps),
           out.has_i_dt ? kDeadtimeLaw : (P != nullptr ? kDeadtime : kDeadtimePaper));
  // after the compare values are written: the law's state update (off the ADC -> compare path)
  law.commit(lim.v, lim.limited);
  return RunResult{th, i_dq, lim.v, out.omega_e_Q16_radps, lim.limited};
}
template <class Law, const ctl::CurrentPredictor* P>
[[gnu::noinline]] RunResult run_law(Law& law, const std::int32_t* gains, const ctl::RefSample& ref, const ctl::CurrentRef& iref,
                  fx::angle_q32 theta_s, q31 ia, q31 ib, q31 ic, q31 v_bus_pu, std::uint16_t vb, std::int32_t omega_meas) {
  return run_law_body<Law, P>(law, gains, ref, iref, theta_s, ia, ib, ic, v_bus_pu, vb, omega_meas);
}

}  // namespace run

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

[[gnu::cold]] void init() {
  hal::gates_disable();
  g_drive.~Drive();
  new (&g_drive) Drive{};
  reset_law(g_drive);
  write_zero_vector();
  protect_reset();
  poll_commands();
  // Boot check of every shipped gain table (protect.cpp: CRC-32, format, grid; paper_20k must
  // carry the tool's discrete-loop flag), after the boot command batch (a test may inject a
  // corruption). A failure faults the drive (it cannot run); only checked tables are scheduled.
  if (const FaultCode f = protect_boot_check(); f != FaultCode::none) {
    enter_fault(g_drive, f);
    return;
  }
  g_drive.tables_ok = true;
  // the published buffers hold the gains at omega* = 0 / i* = 0 before anything runs
  g_sched_paper_x = g_sched_robust_w = INT32_MIN;  // schedule afresh
  schedule_gains(Design::paper);
  schedule_gains(Design::robust);
}

// MAIN LOOP. (cold: compiled for size, like the other main-loop code; it inlines the sync
// monitor's step)
[[gnu::cold]] void background() {
  poll_commands();
  protect_background(g_drive);
  sync_background(g_drive);
  if (g_drive.tables_ok) schedule_gains(g_drive.design);
  report_events();
}

// CALLED IN INTERRUPT CONTEXT: once per PWM period, end of the injected conversion.
// Never blocks; no division except the one 32-bit bus reciprocal (UDIV on Cortex-M4).
void isr_adc_eoc() {
  Drive& d = g_drive;
  Probes pr;
  foc::DQ sync_i{0, 0}, sync_v{0, 0};  // RUN: frame currents, previous voltage (loss-of-sync sample)
  std::int32_t sync_w = 0;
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
  protect_isr_measure(ia, ib, ic, vb);

  // Encoder angle and speed (angle source `true` only: a sensorless run never reads the sensor).
  const bool sensor = d.angle == AngleSource::sensor;
  const fx::angle_q32 theta_s = sensor ? hal::position_sensor_q32() : 0U;
  if (sensor && d.have_theta) {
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
    } else if (const FaultCode posted = protect_isr_pending(); posted != FaultCode::none) {
      f = posted;  // stall, open phase, keep-alive (main-loop detectors, protect.cpp)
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
          if (ok && (dev > tol_sum || dev < -tol_sum)) {
            g_protect.isr_detail = static_cast<std::int32_t>(dev >> kOffsetLog2Periods);  // snapshot detail, counts
          }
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
          d.omega_ref_published_Q16.store(0, std::memory_order_relaxed);
          d.i_ref_published_pu.store(0, std::memory_order_relaxed);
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
      modulate(lim.v, kAxis, vb, ctl::predict_current<kDtMotor>(i_dq, g_v_applied, lim.v, 0), kDeadtime);
      g_v_applied = lim.v;
      pr = Probes{0U, 0, 0, i_dq.d, i_dq.q, lim.v.d, lim.v.q, d.id_align_pu, d.omega_hat_Q16_radps, lim.limited};
      if (d.n + 1U >= kRunStartPeriod) {
        reset_law(d);
        enter(d, DriveState::run);
      }
      break;
    }
    case DriveState::run: {
      // Reference double buffer: switch to a published plan once its first period has come.
      // (single core: a compiler fence orders it as an acquire load, no DMB; see take() above)
      const std::uint8_t pend = d.ref_pending.load(std::memory_order_relaxed);
      std::atomic_signal_fence(std::memory_order_acquire);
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
      d.omega_ref_published_Q16.store(ref.omega_Q16_radps, std::memory_order_relaxed);
      d.i_ref_published_pu.store(iref.i_ref_pu, std::memory_order_relaxed);
      run::RunResult r;
      q31 user = iref.i_ref_pu;
      switch (d.design) {
        case Design::paper:
        case Design::paper_without_hinf:
          r = run::run_law<ctl::PaperLaw<kPaperCfg>, nullptr>(g_paper, g_paper_gains.latest(), ref, iref, theta_s, ia, ib, ic, v_bus_pu, vb, d.omega_hat_Q16_radps);
          break;
        case Design::robust:
          r = run::run_law_body<ctl::RobustLaw, &kDtMotor>(g_robust, g_robust_gains.latest(), ref, iref, theta_s, ia, ib, ic, v_bus_pu, vb, 0);
          break;
        case Design::pi:
        default:
          r = run::run_law<PiLaw, &kDtMotor>(g_pi, nullptr, ref, iref, theta_s, ia, ib, ic, v_bus_pu, vb, d.omega_hat_Q16_radps);
          user = g_pi.iq_cmd_pu();
          break;
      }
      // for the loss-of-synchronism monitor (main loop; protect_isr_publish below)
      sync_i = r.i_dq;
      sync_v = g_v_applied;
      sync_w = r.omega_e_Q16;
      g_v_applied = r.v;
      const std::int32_t w_hat =
          d.angle == AngleSource::sensor ? d.omega_hat_Q16_radps : r.omega_e_Q16 / static_cast<std::int32_t>(motor::pole_pairs);
      pr = Probes{r.theta, ref.omega_Q16_radps, iref.i_ref_pu, r.i_dq.d, r.i_dq.q, r.v.d, r.v.q, user, w_hat, r.limited};
      break;
    }
  }
  if (d.state != DriveState::idle && d.state != DriveState::fault && d.n != 0xFFFFFFFFU) ++d.n;
  d.omega_drive_Q16_radps = d.state == DriveState::run ? pr.w_hat : d.omega_hat_Q16_radps;
  protect_isr_publish(pr.w_ref, pr.iq_cmd, pr.theta, sync_i, sync_v, sync_w);  // n_published below is its sequence number
  std::atomic_signal_fence(std::memory_order_release);
  d.n_published.store(d.n, std::memory_order_relaxed);
  publish(d, pr);
  telemetry_isr(d.frames, pr.i_d, pr.i_q, pr.v_d, pr.v_q, pr.w_ref, d.omega_drive_Q16_radps, pr.theta, vb,
                static_cast<std::uint8_t>(d.state), d.fault);  // framed telemetry snapshot (frames.h)
}

}  // namespace hinf::app
