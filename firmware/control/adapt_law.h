// The `robust_adapt` control law: the robust observer-compensator (control/robust_law.h) on a
// table designed with a design resistance R_d below the motor's (config/designs/robust_adapt.toml,
// generated/tables/robust_adapt_gains.h), with online estimates of R and L (issue 16). The
// fixed-point port of the double-precision reference tests/ref_law (its README and DESIGN_NOTES
// give the design); per PWM period:
//   y   = (i_d - I0 - inj, i_q - i*)            inj: the R estimator's d-current injection
//   z_f = z_p + Lk (y - C z_p)
//   U   = -K [z_f; gc nu_prev; x5]               gc = gam / l_margin, gam = L_d / L_hat
//   z_p <- Az z_f + Bz [gc nu_prev; u3], the current rows' 1/L part scaled by gc
//   nu  = U / gc (+ the L tracker's d dither), clipped so the predicted current at k+2 stays
//         within i_lim (then the frame follows the rotor: u3 = p x3 + k delta)
//   v   = v_ff(R_d, L_hat) + L_d nu + (R_hat - R_d) i_mean    i_mean: predicted mean current of
//                                                              the interval the voltage acts over
// The first start_id_s of RUN identify R and L at standstill (a PI current loop to I0 with a d
// voltage dither: R from the mean voltage over the mean current, L from the current steps'
// correlation with the dither); the observer runs beside it, fed what was applied. After it a
// reference governor returns omega from 0 to omega*, and takes over while the law is current or
// voltage limited. R_hat then follows the d voltage residual's correlation with the injection,
// 1/L_hat the current innovation's correlation with the dither (second-order tracker; updated
// after the compare write, so a step's gc is of the gam the period before left).
// I0 is the table's (hold_current_A at standstill); while the reference rests at 0 after a run
// it rises to stop_hold_A (over 50 ms): the rotor held stiffer against the load at the final stop.
// The dead-time compensation is given the predicted mean current less w_hat, an estimate of the
// current measurement's offset (dt_offset_*): an offset w shifts a phase current's true zero
// from the measured one, the compensation flips at the wrong instant and the innovation along
// that phase near its zero carries the sign of w - w_hat (offset_step, after the compare write: a
// step's compensation uses the w_hat of the period before).
//
// Formats (int32 unless said; value = raw * scale):
//   a, b, x3, delta, d, x5, u3, theta_hat, nu_prev    as robust_law.h (nu as L_d nu, Q1.31 V pu)
//   R_hat               Q1.31 of V_base / I_base (15.9 ohm), clamped to [r_min, r_max] R
//   gam (= L_d / L_hat)  int64 Q16.48 (the tracker's resolution), used as Q3.29; clamped to
//                        [1 / l_max, 1 / l_min]; gdot Ts the same format
//   gc, 1 / gc, 1 / gam  Q3.29, computed after the compare write where gam changes (commit, the
//                        end of the identification) for the next step (gc_, rgc_, rg_): 1 / gam
//                        one 32-bit division and one Newton step (recip_q29), 1 / gc = l_margin / gam
//   governor w_g, dw_g   Q15.16 rad/s, Q19.12 rad/s^2 (mechanical)
//   injection phase      periods, modulo its cycle of f_pwm / r_inj_Hz periods (a table of it)
//   R estimator filters  Q1.31 V pu, Q1.31 pu (current), Q15.16 rad/s
//   identification sums  int64 (<= 2000 periods of Q1.31 values)
//   w_hat                Q1.31 pu (law frame), clamped to +-dt_offset_max_A per axis
// Every tuning constant comes from the design file's [adapt] table through the generated header
// (tables::robust_adapt::kAdapt_*); retuning is a design-file change.
#pragma once

#include <cstdint>

#include "control/law.h"
#include "fixed/angle.h"
#include "foc/transforms.h"

namespace hinf::ctl {

// Words of the working gain buffer: the robust layout (robust_law.h kRobustWorkWords: Az, Bz,
// Lk, -K by columns, I0) and the dither's voltage per 1/gc (nu units; main loop: one division).
inline constexpr std::uint16_t kAdaptWorkWords = 76U;

// The compiled-in robust_adapt table interpolated at omega* (Q15.16 rad/s, clamped to the grid)
// in the working format. Rounds to nearest. Never overflows. MAIN LOOP ONLY (one division).
void adapt_schedule(std::int32_t omega_Q16_radps, std::int32_t* work);

class AdaptLaw {
 public:
  void reset();

  // theta_hat at this period's sampling instant (sensorless). CALLED IN INTERRUPT CONTEXT.
  fx::angle_q32 park_angle(fx::angle_q32 /*sensor_q32*/) const { return theta_q32(); }
  static constexpr bool kStepKeepsParkFrame = true;
  // Its current limit also holds LawInput::i_brake_max_pu (the regenerative limit).
  static constexpr bool kLimitsBraking = true;

  // One PWM period (see top). in.gains: adapt_schedule's buffer (null: feedforward only, frame at
  // omega*). Formats of control/law.h. Rounds to nearest per product. Saturates when storing.
  // Gives the dead-time compensation its predicted mean current less w_hat (LawOutput::has_i_dt)
  // outside the identification. CALLED IN INTERRUPT CONTEXT.
  LawOutput step(const LawInput& in);

  // After the compare values are written: nu_prev from the APPLIED voltage (the requested nu when
  // not limited, else the inverse of v = v_ff + v_R + M nu to third order, |error| <= |H|^3 with
  // |H| <= (R_hat - R_d) Ts / (2 L_ctrl) < 0.07), the L tracker and the next gc, the offset
  // estimate, the frame, the R estimator, the governor, the identification.
  // CALLED IN INTERRUPT CONTEXT.
  void commit(foc::DQ v_applied_pu, bool limited);

  fx::angle_q32 theta_q32() const { return static_cast<fx::angle_q32>(theta_ >> 31U); }
  // The estimates: R_hat in Q1.31 of V_base / I_base; L_hat / L_motor in Q3.29 (= 1 / gam), as
  // of the last commit.
  std::int32_t r_hat_pu() const { return r_hat_; }
  std::int32_t l_rel_q29() const;
  bool identifying() const { return n_ < kIdPeriods(); }

 private:
  static std::uint32_t kIdPeriods();
  foc::DQ ident_step(const LawInput& in);
  void ident_commit(std::int32_t v_app_d);
  // predicted state and currents for frame correction u3 (writes zn_, i1_, i2_): the sums without
  // u3 first (per row: the int64 sum, and the current rows' scaled 1/L part), then the rows with u3
  struct PredictSums {
    std::int64_t f[5];
    std::int32_t m[2];
  };
  PredictSums predict_sums(const std::int32_t* g, std::int32_t gc, std::int32_t nk_d, std::int32_t nk_q) const;
  void predict(const std::int32_t* g, const PredictSums& p, std::int32_t u3);
  void set_gain();
  void l_track(std::int32_t r0);
  void offset_step(fx::angle_q32 theta, std::int32_t r0, std::int32_t r1, std::int32_t we);
  // (gn: G nu of the command it was given)
  bool clip(const std::int32_t* g, std::int32_t gc, std::int32_t rgc, std::int32_t& nu_d, std::int32_t& nu_q,
            foc::DQ& gn) const;
  // gc (Bz_2x2 x), x in nu units: current, Q1.31 pu
  foc::DQ g_times(const std::int32_t* g, std::int32_t gc, std::int32_t xd, std::int32_t xq) const;

  // observer-compensator
  std::int32_t zp_[5] = {0, 0, 0, 0, 0}, zf_[5] = {0, 0, 0, 0, 0}, zn_[5] = {0, 0, 0, 0, 0};
  std::int32_t nu_d_ = 0, nu_q_ = 0, x5_ = 0, u3_ = 0, w_frame_ = 0, we_g_ = 0;
  std::uint64_t theta_ = 0U;
  std::int32_t i1_d_ = 0, i1_q_ = 0, i2_d_ = 0, i2_q_ = 0;
  std::int32_t inj_sc1_ = 0, inj_sc2_ = 0, i_ref_ = 0;  // the injection at k+1, k+2; this step's i*
  std::int32_t r0_ = 0, r1_ = 0;  // this step's innovation (for the L tracker and w_hat in commit)
  // this step, for commit
  const std::int32_t* g_ = nullptr;
  std::int32_t vff_d_ = 0, vff_q_ = 0, dr_ = 0, nu_cmd_d_ = 0, nu_cmd_q_ = 0;
  std::int32_t i_meas_d_ = 0, i_meas_q_ = 0, w_ref_in_ = 0;
  bool clipped_ = false;
  std::int32_t brake_max_ = 0;  // this step's braking limit on the predicted q current (Q1.31 pu)
  bool ran_ = false;        // the reference has been beyond hold_zero_radps
  std::int32_t stop_ex_ = 0;  // the holding current's rise at rest after a run (Q1.31 pu)
  std::int32_t i0_ = 0;       // this step's I0 (Q1.31 pu)
  // governor
  std::int32_t w_g_ = 0, dw_g_ = 0;
  bool gov_on_ = false;
  // L tracker
  std::int64_t gam_ = 0, gdot_ = 0;  // Q16.48
  std::int32_t rg_ = 0;  // recip_q29(gam_ >> 19) = L_hat / L_d, Q3.29, as of the last commit
  std::int32_t gc_ = 0, rgc_ = 0;  // gam / l_margin and its inverse, Q3.29, as of the last commit
  std::int32_t gc_prev_ = 0;  // the gc of the step before (the one the innovation's prediction used)
  // dead-time offset estimate w_hat; the compensation's current given one and two steps ago
  std::int32_t off_d_ = 0, off_q_ = 0, dt0_d_ = 0, dt0_q_ = 0, dt1_d_ = 0, dt1_q_ = 0, dt2_d_ = 0, dt2_q_ = 0;
  std::int8_t sgn_ = 0, dith_sgn_ = 0, phi_sgn_ = 0;  // this step's dither, the last step's, the one the next innovation carries
  std::int32_t dith_gc_ = 0, phi_gc_ = 0;
  std::uint32_t lfsr_ = 0x2545F491U;
  // R estimator
  std::int32_t r_hat_ = 0;
  std::uint32_t inj_k_ = 0U;  // the injection's phase, periods (mod its period)
  std::int32_t inj_now_ = 0, inj_prev_ = 0, h_f_ = 0, e_d_f_ = 0, i_d_f_ = 0, w_r_f_ = 0, w_rot_prev_ = 0;
  std::int32_t v_prev_d_ = 0, v_prev_q_ = 0, v_prev2_d_ = 0, v_prev2_q_ = 0, i_prev_d_ = 0, i_prev_q_ = 0, w_frame_prev_ = 0;
  bool have_prev_ = false;
  std::uint32_t n_ = 0U;
  // identification
  std::int32_t id_ed_ = 0, id_eq_ = 0, id_xd_ = 0, id_xq_ = 0, id_ip_ = 0;
  std::int8_t id_dith_[2] = {0, 0};
  std::int64_t id_sdi_ = 0, id_sv_ = 0, id_si_ = 0;
  std::uint32_t id_ndi_ = 0U;
};

}  // namespace hinf::ctl
