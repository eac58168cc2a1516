// The voltage-equation monitor: one low-pass of the applied voltage and the measured current,
// two tests on it. Is the control frame's angle consistent with the back-EMF (sensorless:
// loss of synchronism)? Is the measured bus consistent with the voltage the motor takes?
//
// The modulator turns a voltage request v into duty cycles with the MEASURED bus, so the motor
// gets v / s, s = v_bus_measured / v_bus_true. In the control frame (angle theta_f, delta =
// theta - theta_f) the motor's voltage equation is
//     v / s = M + E,   M = R i + L di/dt + j w_e L i,   E = j w_e phi e^(j delta),  |E| = F = phi |w_e|,
// with what the firmware knows: the applied voltage, the measured current, the frame speed w_e,
// the design's R and L (never a law's online estimates: a fault the monitor must see, such as a
// wrong bus reading, corrupts them first, and a monitor that agrees with the estimator checks
// nothing). v and i are low-passed
// (first order, 2^-kSyncFilterLog2 per record: tau = 3.2 ms at 20 kHz); L di/dt is the filtered
// current's step (the filter commutes with the derivative). The back-EMF in the frame is
// e = v - M (= E when s = 1).
//
// FRAME test (sensorless only). When the frame turns at |w_e| >= kSyncMinSpeed (below it the EMF
// is too small to judge), the estimate is INCONSISTENT when
//     sign(w_e) e_q < F / 4      (|delta| > 75 deg, or the rotor stands while the frame turns:
//                                 no EMF where one is expected), or
//     |e_d| > sign(w_e) e_q      (|delta| > 45 deg).
// An up/down count, +1 per inconsistent period and -1 per consistent one (down to 0; restarted
// below kSyncMinSpeed), reaching kSyncTripPeriods (20 ms of net inconsistency) trips the drive
// (FaultCode::loss_of_sync, detail kSyncDetailFrame): a lost frame that is by chance consistent
// for a few ms still trips, a healthy one stays at zero. (Held instead of restarted below the
// minimum speed, the count gathers a noisy healthy frame's scattered inconsistent periods across
// its low-speed passages: Fig. 6 at 35 dB tripped at 0.52 s.)
//
// SCALE test: s is judged from the filtered v and i:
//   - frame known (encoder, delta = 0): s = |v| / |M + E|;
//   - estimated frame (delta unknown): |v - s M| = s F, one positive root s when F > |M|
//     (g(s) = (|M|^2 - F^2) s^2 - 2 (v.M) s + |v|^2 falls through zero once; judged only with
//     |M|^2 < 7/8 F^2, a well-separated root): s < 2/3 when g(2/3) < 0, s > 3/2 when g(3/2) > 0.
// IMPLAUSIBLE when s is outside [2/3, 3/2]: with the encoder the bus reading is wrong
// (FaultCode::bus_implausible); sensorless, F rests on the frame's own speed estimate, which a
// ghost frame (one turning at the wrong speed, e.g. pi off and reversed) scales as a wrong bus
// reading would, so there the trip is FaultCode::loss_of_sync (detail kSyncDetailScale). The count
// HOLDS (no judgment) where the model's own uncertainty could move s that far: below the minimum
// speed; while a sensorless frame's EMF points more than 45 deg off its q axis (the frame test's
// case); and when
//     U = (R (|i_d| + |i_q|) + |w_e L| (|i_d| + |i_q|) + |L di_d| + |L di_q|) / 2 + 0.1 V
// exceeds |M + E| / 3 (frame known) or |v| / 3 (estimated frame): R and L known to 1/2 (the
// suite's R x0.8 .. x1.4, L x0.5 .. x1.5, a 359 mH motor's L di/dt at start). Modelled over
// that range, a true reading gives s in [0.78, 1.30] (frame known) and [0.83, 1.25] (estimated,
// |delta| <= 0.7), and a reading off by 1.72 or 0.55 trips wherever it is judged. Up/down count,
// 20 ms, as the frame test.
//
// It runs in the MAIN LOOP on the ISR's latest record (sync.cpp: sync_background, the sequence-
// checked copy protect_background made in the same pass): one filter step per record seen, and
// the tests on every kSyncStridePeriods-th period (the filtered values move by 1/16 of their
// step in that time), the counts advanced by the periods since the last test (a slower main loop
// filters and judges fewer records, over the same time). Detection: filter
// rise (~3 tau) + 20 ms for a steady error, longer for an intermittent one (firmware/README.md).
//
// Formats: voltages and currents Q1.31 per unit (units/per_unit.h); w_e Q15.16 rad/s (electrical);
// reactance X = w_e L I_base / V_base in Q8.23 (|X| < 256: 359 mH at 1000 rad/s is 22.6); the
// terms Q1.31, products in int64 (shifts toward -inf), saturating when stored; the scale test in
// Q1.12 (>> 19, 15 mV at 63 V V_base: a 3/2 test needs no more), every square and sum an int32
// below 2^30; the filters round toward -inf (a 2^-25 pu bias).
#pragma once

#include <cstdint>

#include "app/protect.h"
#include "control/feedforward.h"
#include "drive/drive.h"
#include "fixed/q.h"
#include "foc/transforms.h"
#include "units/per_unit.h"

namespace hinf::app {

inline constexpr unsigned kSyncFilterLog2 = 6U;
inline constexpr std::uint16_t kSyncTripPeriods = 400U;  // 20 ms at 20 kHz
inline constexpr std::uint32_t kSyncStridePeriods = 4U;  // periods between two tests (sync_background)
// loss_of_sync's detail: the EMF's direction or its quarter (the frame test), or its magnitude
// against the frame's speed (the scale test in an estimated frame).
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

enum class EmfVerdict : std::uint8_t { ok, frame_lost, scale_implausible };

class EmfMonitor {
 public:
  void reset() { *this = EmfMonitor{}; }
  // One record: v_applied the voltage applied during the sampled interval (Q1.31 pu, the previous
  // period's limited request), i the measured currents in the same frame, w_e the frame speed;
  // frame_known: the encoder's frame (delta = 0, no frame test); periods: PWM periods since the
  // previous record (>= 1). A verdict other than ok: the drive must trip. MAIN LOOP (sync.cpp: -Os on the MCU).
  EmfVerdict step(foc::DQ v_applied, foc::DQ i, std::int32_t w_e_Q16, const SyncCoefs& c, bool frame_known,
                  std::uint32_t periods = 1U);
  // step() in two halves: the filters on every record, the tests on some (periods: PWM periods
  // since the previous judge; L di/dt is the filtered current's change over them).
  void filter_record(foc::DQ v_applied, foc::DQ i);
  EmfVerdict judge(std::int32_t w_e_Q16, const SyncCoefs& c, bool frame_known, std::uint32_t periods);

 private:
  static constexpr std::int32_t kUncertainFloor_q12 = pu::volts_pu(0.1) >> 19;  // dead-time residual, ADC
  foc::DQ v_{}, i_{}, i_judged_{};
  std::uint16_t lost_ = 0U, scale_ = 0U;
};

// MAIN LOOP: one monitor step on the ISR's latest RUN record (EmfMonitor), `s` with its sequence
// number `seq` as protect_background copied it in this pass; a trip is posted to the ISR, which
// turns the gates off at its next period (protect_post).
void sync_background(drive::Drive& d, const RecordCopy& s, std::uint32_t seq);
// Back to the power-on state (init).
void sync_reset();

}  // namespace hinf::app
