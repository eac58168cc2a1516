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

namespace hinf::app {

inline constexpr unsigned kSyncFilterLog2 = 6U;
inline constexpr std::uint16_t kSyncTripPeriods = 400U;  // 20 ms at 20 kHz

struct SyncCoefs {
  ctl::Coef r_pu;         // R I_base / V_base (V pu per A pu)
  ctl::Coef x_per_w;      // L I_base / V_base * 2^23 / 2^16: Q16 rad/s -> Q8.23 reactance
  ctl::Coef emf_per_w;    // phi / V_base * 2^31 / 2^16: Q16 rad/s (electrical) -> Q1.31 V pu
  std::int32_t w_min_Q16; // kSyncMinSpeed, electrical Q15.16 rad/s
  bool ok;
};

// COMPILE TIME ONLY (double).
constexpr SyncCoefs make_sync_coefs(double R_ohm, double L_H, double phi_Wb, double i_base_A, double v_base_V,
                                    double w_min_radps) {
  const ctl::CoefBuild r = ctl::make_coef(R_ohm * i_base_A / v_base_V);
  const ctl::CoefBuild x = ctl::make_coef(L_H * i_base_A / v_base_V * 8388608.0 / 65536.0);
  const ctl::CoefBuild e = ctl::make_coef(phi_Wb / v_base_V * 2147483648.0 / 65536.0);
  return SyncCoefs{r.c, x.c, e.c, static_cast<std::int32_t>(w_min_radps * 65536.0), r.ok && x.ok && e.ok};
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
      return false;
    }
    const std::int64_t eq_s = w_e_Q16 >= 0 ? std::int64_t{eq_} : -std::int64_t{eq_};
    const std::int32_t emf = ctl::apply(w_e_Q16 >= 0 ? w_e_Q16 : -w_e_Q16, c.emf_per_w);
    const std::int64_t ed_abs = ed_ >= 0 ? std::int64_t{ed_} : -std::int64_t{ed_};
    const bool inconsistent = 4 * eq_s < emf || ed_abs > eq_s;
    const std::uint32_t b = std::uint32_t{bad_} + periods;
    bad_ = inconsistent ? static_cast<std::uint16_t>(b > kSyncTripPeriods ? kSyncTripPeriods : b)
                        : static_cast<std::uint16_t>(bad_ > periods ? bad_ - periods : 0U);
    return bad_ >= kSyncTripPeriods;
  }
  // The filtered EMF (Q1.31 V pu), for probes and the snapshot.
  std::int32_t emf_d_pu() const { return ed_; }
  std::int32_t emf_q_pu() const { return eq_; }

 private:
  std::int32_t ed_ = 0, eq_ = 0;
  std::uint16_t bad_ = 0U;
};

// Bus-reading plausibility with the encoder's frame (design pi: the frame is the rotor's, so the
// voltage equation judges the bus reading instead of the angle; not the paper design, whose 359 mH
// motor needs an L di/dt the equation leaves out: its start alone moves the ratio past 3/2). The modulator turns a voltage
// request into duty cycles with the MEASURED bus, so the voltage the motor gets is the request times
// k = v_bus_true / v_bus_measured. The q voltage the motor needs, R i_q + w_e L i_d + phi w_e, against
// the one the firmware applied (both low-passed like the EMF above): their ratio is k. The reading
// is IMPLAUSIBLE when k is outside [2/3, 3/2] while the needed voltage is at least phi w at the
// monitor's minimum speed (margin: at i_max and that speed R x0.8 .. x1.4 alone puts the ratio at
// 1.18 .. 0.77, a 20 % bus error alone at 1.2 / 0.8; both at once may trip); an up/down count
// reaching kSyncTripPeriods (20 ms) trips (FaultCode::bus_implausible). Formats as SyncMonitor.
// MAIN LOOP.
class BusScaleMonitor {
 public:
  void reset() { *this = BusScaleMonitor{}; }
  bool step(foc::DQ v_applied, foc::DQ i, std::int32_t w_e_Q16, const SyncCoefs& c, std::uint32_t periods = 1U) {
    const std::int32_t x_Q23 = ctl::apply(w_e_Q16, c.x_per_w);
    const std::int64_t need = std::int64_t{ctl::apply(i.q, c.r_pu)} + fx::rshift_round(std::int64_t{x_Q23} * i.d, 23U) +
                              ctl::apply(w_e_Q16, c.emf_per_w);
    need_ = fx::sat_q31(need_ + ((fx::sat_q31(need) - std::int64_t{need_}) >> kSyncFilterLog2));
    vq_ = fx::sat_q31(vq_ + ((std::int64_t{v_applied.q} - vq_) >> kSyncFilterLog2));
    const bool fwd = w_e_Q16 >= 0;
    const std::int64_t n = fwd ? std::int64_t{need_} : -std::int64_t{need_};
    const std::int64_t v = fwd ? std::int64_t{vq_} : -std::int64_t{vq_};
    if (n < ctl::apply(c.w_min_Q16, c.emf_per_w)) return false;  // too little voltage to judge: the count holds
    const bool implausible = 2 * n > 3 * v || 2 * v > 3 * n;
    const std::uint32_t b = std::uint32_t{bad_} + periods;
    bad_ = implausible ? static_cast<std::uint16_t>(b > kSyncTripPeriods ? kSyncTripPeriods : b)
                       : static_cast<std::uint16_t>(bad_ > periods ? bad_ - periods : 0U);
    return bad_ >= kSyncTripPeriods;
  }

 private:
  std::int32_t need_ = 0, vq_ = 0;
  std::uint16_t bad_ = 0U;
};

// MAIN LOOP: one monitor step on the ISR's latest RUN record (sensorless runs: the synchronism;
// with the encoder: the bus reading's plausibility, BusScaleMonitor); a trip is posted
// to the ISR, which turns the gates off at its next period (protect_post).
void sync_background(drive::Drive& d);
// Back to the power-on state (init).
void sync_reset();

}  // namespace hinf::app
