// Loss-of-synchronism detector: is the control frame's angle still consistent with the back-EMF?
//
// In the control frame (angle theta_f, delta = theta - theta_f) the motor's voltage equation
// gives the back-EMF from what the firmware knows (applied voltage, measured current, frame
// speed w_e, the design's R and L; the L di/dt term is left to the low-pass filter):
//     e_d = v_d - R i_d + w_e L i_q  = -phi w sin(delta)
//     e_q = v_q - R i_q - w_e L i_d  =  phi w cos(delta)
// Both components are low-passed (first order, 2^-kSyncFilterLog2 per period: tau = 3.2 ms at
// 20 kHz). When the frame turns at |w_e| >= kSyncMinSpeed (below it the EMF is too small to
// judge), the estimate is INCONSISTENT when
//     sign(w_e) e_q < phi |w_e| / 4      (|delta| > 75 deg, or the rotor stands while the frame
//                                         turns: no EMF where one is expected), or
//     |e_d| > sign(w_e) e_q               (|delta| > 45 deg).
// An up/down count, +1 per inconsistent period and -1 per consistent one (down to 0; restarted
// below kSyncMinSpeed), reaching kSyncTripPeriods (20 ms of net inconsistency) trips the drive
// (FaultCode::loss_of_sync; gates off first): a lost frame that is by chance consistent for a few
// ms still trips, a healthy one (consistent nearly every period) stays at zero. Detection: filter
// rise (~3 tau) + 20 ms for a steady error, longer for an intermittent one (see firmware/README.md).
// It runs in the MAIN LOOP on the ISR's latest record (sync.cpp: sync_background, a sequence-
// checked copy): one filter step per record seen, the trip counter advanced by the periods the
// record stands for (a slower main loop judges fewer records, over the same time).
// The test is design-independent; the coefficients are the active design's motor (SyncCoefs).
//
// Formats: voltages and currents Q1.31 per unit (units/per_unit.h); w_e Q15.16 rad/s (electrical);
// reactance X = w_e L I_base / V_base in Q8.23 (|X| < 256: 359 mH at 1000 rad/s is 22.6);
// EMF Q1.31 V pu. Products in int64, rounding to nearest once per term, saturating when stored.
#pragma once

#include <cstdint>

#include "control/feedforward.h"
#include "drive/drive.h"
#include "fixed/q.h"
#include "foc/transforms.h"
#include "units/per_unit.h"

namespace hinf::app {

inline constexpr unsigned kSyncFilterLog2 = 6U;
inline constexpr std::uint16_t kSyncTripPeriods = 400U;  // 20 ms at 20 kHz
// loss_of_sync's detail: the EMF's direction or its quarter (SyncMonitor), or its magnitude
// against the frame's speed (BusScaleMonitor in an estimated frame).
inline constexpr std::int32_t kSyncDetailFrame = 1;
inline constexpr std::int32_t kSyncDetailScale = 2;

struct SyncCoefs {
  ctl::Coef r_pu;         // R I_base / V_base (V pu per A pu)
  ctl::Coef x_per_w;      // L I_base / V_base * 2^23 / 2^16: Q16 rad/s -> Q8.23 reactance
  ctl::Coef emf_per_w;    // phi / V_base * 2^31 / 2^16: Q16 rad/s (electrical) -> Q1.31 V pu
  ctl::Coef l_per_ts;     // L f_pwm I_base / V_base: a current step per period (A pu) -> L di/dt (V pu)
  std::int32_t w_min_Q16; // kSyncMinSpeed, electrical Q15.16 rad/s
  bool ok;
};

// COMPILE TIME ONLY (double).
constexpr SyncCoefs make_sync_coefs(double R_ohm, double L_H, double phi_Wb, double i_base_A, double v_base_V,
                                    double w_min_radps, double periods_per_s = pu::kPwmPeriodsPerSecond) {
  const ctl::CoefBuild r = ctl::make_coef(R_ohm * i_base_A / v_base_V);
  const ctl::CoefBuild x = ctl::make_coef(L_H * i_base_A / v_base_V * 8388608.0 / 65536.0);
  const ctl::CoefBuild e = ctl::make_coef(phi_Wb / v_base_V * 2147483648.0 / 65536.0);
  const ctl::CoefBuild l = ctl::make_coef(L_H * periods_per_s * i_base_A / v_base_V);
  return SyncCoefs{r.c, x.c, e.c, l.c, static_cast<std::int32_t>(w_min_radps * 65536.0), r.ok && x.ok && e.ok && l.ok};
}

class SyncMonitor {
 public:
  void reset() { *this = SyncMonitor{}; }

  // One period: v_applied the voltage applied during the sampled interval (Q1.31 pu, the previous
  // period's limited request), i the measured currents in the same frame, w_e the frame speed.
  // periods: PWM periods since the previous sample (>= 1). Returns true when the drive must trip.
  // MAIN LOOP (sync.cpp sync_background).
  bool step(foc::DQ v_applied, foc::DQ i, std::int32_t w_e_Q16, const SyncCoefs& c, std::uint32_t periods = 1U) {
    const std::int32_t x_Q23 = ctl::apply(w_e_Q16, c.x_per_w);  // saturates beyond |X| = 256
    const std::int64_t ed = std::int64_t{v_applied.d} - ctl::apply(i.d, c.r_pu) +
                            fx::rshift_round(std::int64_t{x_Q23} * i.q, 23U);
    const std::int64_t eq = std::int64_t{v_applied.q} - ctl::apply(i.q, c.r_pu) -
                            fx::rshift_round(std::int64_t{x_Q23} * i.d, 23U);
    // e_f += (e - e_f) / 2^6, arithmetic shift (rounds toward -inf: a filter, 2^-25 pu bias)
    ed_ = fx::sat_q31(ed_ + ((fx::sat_q31(ed) - std::int64_t{ed_}) >> kSyncFilterLog2));
    eq_ = fx::sat_q31(eq_ + ((fx::sat_q31(eq) - std::int64_t{eq_}) >> kSyncFilterLog2));
    const bool fast = w_e_Q16 >= c.w_min_Q16 || w_e_Q16 <= -c.w_min_Q16;
    if (!fast) {
      bad_ = 0U;
      aligned_ = false;
      return false;
    }
    const std::int64_t eq_s = w_e_Q16 >= 0 ? std::int64_t{eq_} : -std::int64_t{eq_};
    const std::int32_t emf = ctl::apply(w_e_Q16 >= 0 ? w_e_Q16 : -w_e_Q16, c.emf_per_w);
    const std::int64_t ed_abs = ed_ >= 0 ? std::int64_t{ed_} : -std::int64_t{ed_};
    aligned_ = ed_abs <= eq_s;
    const bool inconsistent = 4 * eq_s < emf || ed_abs > eq_s;
    const std::uint32_t b = std::uint32_t{bad_} + periods;
    bad_ = inconsistent ? static_cast<std::uint16_t>(b > kSyncTripPeriods ? kSyncTripPeriods : b)
                        : static_cast<std::uint16_t>(bad_ > periods ? bad_ - periods : 0U);
    return bad_ >= kSyncTripPeriods;
  }
  // Whether the last period's EMF pointed within 45 deg of the frame's q axis (its magnitude not
  // judged: a wrong bus reading scales it, BusScaleMonitor's case). False below the minimum speed.
  bool aligned() const { return aligned_; }
  // The filtered EMF (Q1.31 V pu), for probes and the snapshot.
  std::int32_t emf_d_pu() const { return ed_; }
  std::int32_t emf_q_pu() const { return eq_; }

 private:
  std::int32_t ed_ = 0, eq_ = 0;
  std::uint16_t bad_ = 0U;
  bool aligned_ = false;
};

// Bus-reading plausibility: does the voltage the motor takes agree with the measured bus? The
// modulator turns a voltage request v into duty cycles with the MEASURED bus, so the motor gets
// v / s with s = v_bus_measured / v_bus_true. Its voltage equation, in the control frame,
//     v / s = M + E,   M = R i + L di/dt + j w_e L i,   E = j w_e phi e^(j delta),  |E| = F = phi |w_e|,
// judges s from the filtered v and i (first order as above; L di/dt from the filtered current's
// step, so the filter commutes with the derivative):
//   - frame known (encoder, delta = 0): s = |v| / |M + E|;
//   - estimated frame (delta unknown): |v - s M| = s F, one positive root s when F > |M|
//     (g(s) = (|M|^2 - F^2) s^2 - 2 (v.M) s + |v|^2 falls through zero once; judged only with
//     |M|^2 < 7/8 F^2, a well-separated root): the reading is implausible when g(2/3) < 0 or
//     g(3/2) > 0, without solving.
// IMPLAUSIBLE when s is outside [2/3, 3/2]: with the encoder the bus reading is wrong
// (FaultCode::bus_implausible); sensorless, F rests on the frame's own speed estimate, which a
// ghost frame (one turning at the wrong speed, e.g. pi off and reversed) scales as a wrong bus
// reading would, so there the trip is FaultCode::loss_of_sync (detail kSyncDetailScale). The count HOLDS (no judgment) where the model's own
// uncertainty could move s that far: below the monitor's minimum speed; while the sensorless frame's
// EMF points more than 45 deg off its q axis (SyncMonitor::aligned: a lost frame is loss_of_sync's); and when
//     U = r_tol R (|i_d| + |i_q|) + l_tol (|w_e L| (|i_d| + |i_q|) + |L di_d| + |L di_q|) + 0.1 V
// exceeds |M + E| / 3 (frame known) or |v| / 3 (estimated frame). r_tol, l_tol: 1/2 for a
// design with fixed R, L (the suite's R x0.8 .. x1.4 and L x0.5 .. x1.5, a 359 mH motor's L di/dt
// at start), 1/16 and 1/4 around a law's online estimates (BusModel; robust_adapt's R estimate holds
// 3.5 %). Modelled over that range, a
// true reading gives s in [0.78, 1.30] (frame known) and [0.83, 1.25] (estimated, |delta| <= 0.7), and a reading
// off by 1.72 or 0.55 trips wherever it is judged. An up/down count reaching kSyncTripPeriods
// (20 ms) trips. Formats: inputs as SyncMonitor; the comparison in
// Q1.28 (the Q1.31 terms saturated, then >> 3) so every square and sum of squares is below 2^62;
// the filters round toward -inf like SyncMonitor's. MAIN LOOP.
struct BusModel {
  std::int32_t r_hat_pu = 0;   // the law's R estimate (Q1.31 of V_base / I_base), 0: the design's R
  std::int32_t l_rel_q29 = 0;  // the law's L estimate / L (Q3.29), 0: the design's L
  bool frame_known = true;     // the encoder's frame (delta = 0)
  bool frame_consistent = true;
};

class BusScaleMonitor {
 public:
  void reset() { *this = BusScaleMonitor{}; }
  bool step(foc::DQ v_applied, foc::DQ i, std::int32_t w_e_Q16, const SyncCoefs& c, const BusModel& m,
            std::uint32_t periods = 1U) {
    const foc::DQ i_prev = i_;
    v_.d = filter(v_.d, v_applied.d);
    v_.q = filter(v_.q, v_applied.q);
    i_.d = filter(i_.d, i.d);
    i_.q = filter(i_.q, i.q);
    const std::int64_t F = ctl::apply(w_e_Q16 >= 0 ? w_e_Q16 : -w_e_Q16, c.emf_per_w);
    if (F < ctl::apply(c.w_min_Q16, c.emf_per_w) || !m.frame_consistent) return false;  // the count holds
    const bool est = m.r_hat_pu != 0;
    // R i, Q1.31 (the estimate, or the design's coefficient)
    const std::int64_t ri_d = est ? fx::rshift_round(std::int64_t{m.r_hat_pu} * i_.d, 31U) : ctl::apply(i_.d, c.r_pu);
    const std::int64_t ri_q = est ? fx::rshift_round(std::int64_t{m.r_hat_pu} * i_.q, 31U) : ctl::apply(i_.q, c.r_pu);
    // X = w_e L (Q8.23) and L di per period (Q1.31), scaled by the law's L estimate when it has one
    std::int64_t x = ctl::apply(w_e_Q16, c.x_per_w);
    const std::int32_t per = static_cast<std::int32_t>(periods);
    std::int64_t ldi_d = ctl::apply(fx::sat_q31(std::int64_t{i_.d} - i_prev.d), c.l_per_ts) / per;
    std::int64_t ldi_q = ctl::apply(fx::sat_q31(std::int64_t{i_.q} - i_prev.q), c.l_per_ts) / per;
    if (m.l_rel_q29 != 0) {
      x = fx::rshift_round(x * m.l_rel_q29, 29U);
      ldi_d = fx::rshift_round(ldi_d * m.l_rel_q29, 29U);
      ldi_q = fx::rshift_round(ldi_q * m.l_rel_q29, 29U);
    }
    const std::int64_t xi_d = fx::rshift_round(x * i_.d, 23U), xi_q = fx::rshift_round(x * i_.q, 23U);
    const std::int64_t md31 = ri_d + ldi_d - xi_q, mq31 = ri_q + ldi_q + xi_d;
    const std::int64_t md = q28(md31), mq = q28(mq31);
    const std::int64_t i1 = abs64(i_.d) + abs64(i_.q);
    const std::int64_t r1 = abs64(ri_d) + abs64(ri_q);
    const std::int64_t x1 = fx::rshift_round(abs64(x) * i1, 23U) + abs64(ldi_d) + abs64(ldi_q);
    const std::int64_t u = q28((est ? (r1 >> 4) + (x1 >> 2) : (r1 >> 1) + (x1 >> 1)) + kUncertainFloor_pu);
    const std::int64_t vd = q28(v_.d), vq = q28(v_.q), f = q28(F);
    const std::int64_t vv = vd * vd + vq * vq;
    bool implausible = false;
    if (m.frame_known) {
      const std::int64_t nd = md, nq = q28(w_e_Q16 >= 0 ? mq31 + F : mq31 - F);
      const std::int64_t nn = nd * nd + nq * nq;
      if (9 * u * u > nn) return false;
      implausible = 9 * vv < 4 * nn || 4 * vv > 9 * nn;
    } else {
      const std::int64_t mm = md * md + mq * mq;
      if (8 * mm >= 7 * f * f || 9 * u * u > vv) return false;
      const std::int64_t a = mm - f * f, b = vd * md + vq * mq;
      implausible = 4 * a - 12 * b + 9 * vv < 0 || 9 * a - 12 * b + 4 * vv > 0;
    }
    const std::uint32_t n = std::uint32_t{bad_} + periods;
    bad_ = implausible ? static_cast<std::uint16_t>(n > kSyncTripPeriods ? kSyncTripPeriods : n)
                       : static_cast<std::uint16_t>(bad_ > periods ? bad_ - periods : 0U);
    return bad_ >= kSyncTripPeriods;
  }

 private:
  static constexpr std::int64_t kUncertainFloor_pu = pu::volts_pu(0.1);  // dead-time residual, ADC
  static std::int32_t filter(std::int32_t y, std::int32_t x) {
    return fx::sat_q31(y + ((std::int64_t{x} - y) >> kSyncFilterLog2));
  }
  static std::int64_t abs64(std::int64_t v) { return v < 0 ? -v : v; }
  static std::int64_t q28(std::int64_t v) { return std::int64_t{fx::sat_q31(v)} >> 3; }
  foc::DQ v_{}, i_{};
  std::uint16_t bad_ = 0U;
};

// MAIN LOOP: one monitor step on the ISR's latest RUN record (sensorless runs: the synchronism;
// with the encoder: the bus reading's plausibility, BusScaleMonitor); a trip is posted
// to the ISR, which turns the gates off at its next period (protect_post).
void sync_background(drive::Drive& d);
// Back to the power-on state (init).
void sync_reset();

}  // namespace hinf::app
