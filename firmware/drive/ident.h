// The ident state's period (drive/ident_state.h has the protocol): apply the main loop's
// excitation, sum the window, publish it. Nothing is computed here beyond the excitation and the
// sums; the estimates are the main loop's (app/identify.cpp).
// Timing: one Park, one or two sincos, the voltage limit, a handful of int64 sums; the modulator
// as in RUN. CALLED IN INTERRUPT CONTEXT.
#pragma once

#include <atomic>
#include <cstdint>

#include "control/pi_law.h"
#include "drive/drive.h"
#include "drive/law_step.h"
#include "drive/measure.h"
#include "drive/modulator.h"
#include "fixed/angle.h"
#include "fixed/q.h"
#include "foc/transforms.h"

namespace hinf::drive {

namespace ident_detail {
// Q1.47 integrator step with the conditional-integration anti-windup of control/pi_law.h.
[[gnu::always_inline]] inline std::int64_t integrate(std::int64_t x, fx::q31 e, ctl::Coef c) {
  return ctl::pi_detail::integrate(x, e, c);
}
}  // namespace ident_detail

// Out of line (drive/ident.cpp, flash): the ident state is not on the RUN path, and CCM keeps
// its room for that. CALLED IN INTERRUPT CONTEXT.
Actuation state_ident(Drive& d, const Sample& s);

namespace ident_detail {
[[gnu::always_inline]] inline Actuation state_ident_body(Drive& d, const Sample& s) {
  Ident& id = d.ident;
  IdentIsr& w = id.isr;
  // a new command (acquire: its fields were written before cmd_seq)
  const std::uint8_t seq = id.cmd_seq.load(std::memory_order_relaxed);
  std::atomic_signal_fence(std::memory_order_acquire);
  if (seq != w.seq) {
    w.seq = seq;
    w.cmd = id.cmd;
    w.sums = IdentSums{};
    w.k = 0U;
    w.summing = true;
    if (w.cmd.mode == IdentMode::spin && !w.spinning) {
      w.spinning = true;
      w.theta_Q16 = 0U;
      w.w_Q16 = 0;
      w.x_d = std::int64_t{w.cmd.v_pu.d} * 65536;  // Q1.31 -> Q1.47 (a multiply: v may be negative)
      w.x_q = 0;
    }
    if (w.cmd.mode != IdentMode::spin) w.spinning = false;
  }
  const IdentCmd& c = w.cmd;
  const fx::q31 v_max = fx::mul_q31(s.v_bus_pu, kVmaxPerBus);
  const bool sum_now = w.summing && w.k >= c.settle_periods;
  ++w.k;
  fx::SinCos sc{0, fx::kQ31Max};  // theta = 0
  fx::SinCos sc_act = sc;         // the frame the request acts in
  foc::DQ v_req{0, 0};
  const foc::AlphaBeta ab = foc::clarke3(s.i_a_pu, s.i_b_pu, s.i_c_pu);
  foc::DQ i_dq;
  bool reached = false;
  if (c.mode == IdentMode::spin) {
    // the frame speed ramps to the target at the command's rate
    if (w.w_Q16 < c.w_target_Q16) {
      w.w_Q16 = w.w_Q16 + c.accel_Q16 < c.w_target_Q16 ? w.w_Q16 + c.accel_Q16 : c.w_target_Q16;
    } else if (w.w_Q16 > c.w_target_Q16) {
      w.w_Q16 = w.w_Q16 - c.accel_Q16 > c.w_target_Q16 ? w.w_Q16 - c.accel_Q16 : c.w_target_Q16;
    }
    reached = w.w_Q16 == c.w_target_Q16;
    const auto theta_q32 = static_cast<fx::angle_q32>(w.theta_Q16 >> 16U);
    sc = fx::sincos(theta_q32);
    // the request acts 1.5 periods later on average (law_step.h kAdvancePeriods)
    const auto adv = static_cast<std::uint32_t>((w.w_Q16 * 3) >> 17U);
    sc_act = fx::sincos(theta_q32 + adv);
    w.theta_Q16 += static_cast<std::uint64_t>(w.w_Q16);
    i_dq = foc::park(ab, sc);
    const fx::q31 e_d = fx::sub_sat(c.i_ref_pu, i_dq.d), e_q = fx::neg_sat(i_dq.q);
    v_req = foc::DQ{fx::sat_q31(std::int64_t{ctl::apply(e_d, c.kp)} + fx::rshift_round(w.x_d, 16U)),
                    fx::sat_q31(std::int64_t{ctl::apply(e_q, c.kp)} + fx::rshift_round(w.x_q, 16U) +
                                ctl::apply(static_cast<std::int32_t>(w.w_Q16 >> 16U), c.ff_q))};
    // the dither of the voltage modes on both axes (at a few hertz the compare quantum would
    // otherwise bias the window's mean voltage)
    const std::int32_t ph_d = static_cast<std::int32_t>(w.k & 15U) * 2 - 15;
    const std::int32_t ph_q = static_cast<std::int32_t>((w.k + 4U) & 15U) * 2 - 15;
    const foc::DQ v_dith{fx::add_sat(v_req.d, fx::sat_q31((std::int64_t{c.dither_pu} * ph_d) >> 1)),
                         fx::add_sat(v_req.q, fx::sat_q31((std::int64_t{c.dither_pu} * ph_q) >> 1))};
    const foc::VoltageLimitOut lim = foc::limit_voltage(v_dith, v_max);
    if (!lim.limited) {
      w.x_d = ident_detail::integrate(w.x_d, e_d, c.ki_ts16);
      w.x_q = ident_detail::integrate(w.x_q, e_q, c.ki_ts16);
    }
    v_req = lim.v;
    if (sum_now) {
      const std::int64_t wk = w.w_Q16 >> 24U;  // angle_q32 units per period / 256
      w.sums.a += wk * (i_dq.d >> 16);
      w.sums.b += wk * (i_dq.q >> 16);
      w.sums.c += wk;
      w.sums.w2 += wk * wk;
    }
  } else {
    i_dq = foc::park(ab, sc);
    // zero-mean sawtooth over 16 periods: (k mod 16 - 7.5) steps, spans the compare quantum
    const std::int32_t ph = static_cast<std::int32_t>(w.k & 15U) * 2 - 15;
    v_req = foc::DQ{fx::add_sat(c.v_pu.d, fx::sat_q31((std::int64_t{c.dither_pu} * ph) >> 1)), c.v_pu.q};
    std::int8_t sgn = 0;
    if (c.mode == IdentMode::inject) {
      sgn = ((w.k >> c.inj_half_log2) & 1U) != 0U ? -1 : 1;
      fx::q31& ax = c.inj_axis == 0U ? v_req.d : v_req.q;
      ax = fx::add_sat(ax, sgn > 0 ? c.inj_pu : -c.inj_pu);
    }
    v_req = foc::limit_voltage(v_req, v_max).v;
    const fx::q31 i_ax = c.inj_axis == 0U ? i_dq.d : i_dq.q;
    if (sum_now && c.mode == IdentMode::inject) {
      w.sums.a += w.s_hist[1] * (std::int64_t{i_ax} - w.i_prev);
      w.sums.b += w.s_hist[1] * std::int64_t{w.v_hist[1]};
      w.sums.c += w.s_hist[1] * std::int64_t{w.i_prev};
    }
    w.s_hist[1] = w.s_hist[0];
    w.s_hist[0] = sgn;
    w.v_hist[1] = w.v_hist[0];
    w.v_hist[0] = c.inj_axis == 0U ? v_req.d : v_req.q;
    w.i_prev = i_ax;
  }
  if (sum_now) {
    w.sums.v[0] += v_req.d;
    w.sums.v[1] += v_req.q;
    w.sums.i[0] += i_dq.d;
    w.sums.i[1] += i_dq.q;
    ++w.sums.n;
    if (c.window_periods == 0U ? reached : w.sums.n >= c.window_periods) {
      id.sums = w.sums;
      w.summing = false;
      id.done_seq.store(w.seq, std::memory_order_release);
    }
  }
  d.record.control = PeriodRecord::Control{static_cast<fx::angle_q32>(w.theta_Q16 >> 16U), 0, c.i_ref_pu, i_dq, v_req, 0, 0, false, 0, 0};
  return Actuation{false, v_req, sc_act, i_dq, DtComp::predictor, false};
}
}  // namespace ident_detail

}  // namespace hinf::drive
