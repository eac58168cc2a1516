// The `robust` control law: the sensorless observer-compensator of tools/hinf_gains/README.md
// ("The robust design"; gains from tools/hinf_gains, family `robust`, table
// generated/tables/robust_gains.h). Implements the interface of control/law.h.
//
// Per PWM period (the tool's tools/hinf_gains/src/robust.cpp is the source of truth):
//   y   = (i_d - I0, i_q - i*)                               measured in the frame theta_hat
//   z_f = z_p + Lk (y - C z_p)                               C = [I2 0], z = (a, b, x3, delta, d)
//   U   = (nu_d, nu_q, u3) = -K [z_f; nu_prev; x5]
//   in the regen band only (LawInput::i_brake_max_pu < kQ31Max): nu_q moved so the q current the
//   model predicts at k+2 brakes at most i_brake_max_pu, and x5 held while it does (brake_clip)
//   v   = v_ff + L nu                                        (limited by the drive, see commit)
// step() ends here (the ADC -> compare path); commit(), after the compare values are written:
//   z_p <- Az z_f + Bz [nu_prev; u3]                          (nu_prev: the voltage being applied
//                                                              during this period, one-period delay)
//   x5  <- x5 + Ts u3                                        (x5 = theta_hat - theta*)
//   theta_hat <- theta_hat + Ts (p omega* + u3)
//   nu_prev <- (v_applied - v_ff) / L                         (anti-windup by construction)
// The returned frame speed p omega* + u3 is what the drive advances the inverse Park by (1.5 Ts).
//
// State formats (int32 each; value = raw * scale; saturate when stored):
//   a, b      Q1.31 per unit of I_base (units/per_unit.h: 4.0 A), LSB 1.9e-9 A, range +-4 A
//   x3        Q15.16 rad/s (mechanical), LSB 1.5e-5 rad/s, range +-32768 rad/s
//   delta     Q3.28 rad (electrical), LSB 3.7e-9 rad, range +-8 rad
//   d         Q16.15 rad/s^2, LSB 3.1e-5 rad/s^2, range +-65536 rad/s^2 (above KT i_max / J =
//             5.3e4 rad/s^2, the largest load the current limit can balance)
//   nu_prev   L nu in Q1.31 per unit of V_base (63.5 V): LSB 3.0e-8 V = 8.2e-6 A/s, range
//             +-V_base / L = +-1.77e4 A/s (beyond V_base/L the request exceeds any voltage limit)
//   x5        Q7.24 rad, LSB 6.0e-8 rad, range +-128 rad
//   u3        Q15.16 rad/s (electrical)
//   theta_hat uint64, 2^-63 turn per LSB (angle_q32 = bits 31..62); wraps for free.
// Gains: the law reads a WORKING buffer (kRobustWorkWords int32) made in the main loop by
// robust_schedule(): the table interpolated at omega* (gain_interp), then each entry converted
// (one compile-time Coef per entry) to the law's state formats and to ONE shift per output row
// (compile-time, |working mantissa| <= 2^28), so every output is one int64 sum of products with
// one rounding. An entry that is zero at every grid point, or rounds to zero in the working
// format everywhere, is left out of the step at compile time.
#pragma once

#include <cstdint>

#include "control/law.h"
#include "fixed/angle.h"
#include "foc/transforms.h"

namespace hinf::ctl {

// Words of the working gain buffer: the table's 75 entries in the table's order (Az, Bz, Lk, K,
// I0) except the K block (words 50..73), which holds -K by columns (-K(i, j) at 50 + 3 j + i: the
// law accumulates U = (-K) [z_f; nu_prev; x5] column by column); the last (I0) as Q1.31 per unit
// of I_base.
inline constexpr std::uint16_t kRobustWorkWords = 75U;

// Scales (raw per SI unit, as exponents where they are powers of two).
inline constexpr unsigned kRobustX3Frac = 16U, kRobustDeltaFrac = 28U, kRobustDFrac = 15U, kRobustX5Frac = 24U,
                          kRobustU3Frac = 16U;

// Interpolates the compiled-in robust table at omega* (Q15.16 rad/s mechanical; clamped to the
// grid) and converts it to the working format into work[0 .. kRobustWorkWords-1]. Returns the
// table's resolution at omega* (gain_interp's, in Q15.16 rad/s, rounded down).
// Rounds to nearest (gain_interp <= 1 mantissa LSB, then one rounding per entry). Never
// overflows (|working mantissa| <= 2^28 by construction). MAIN LOOP ONLY (one division inside
// gain_interp, a binary search, 75 conversions).
std::int32_t robust_schedule(std::int32_t omega_Q16_radps, std::int32_t* work);

// Converts an already interpolated mantissa row (table format: per-entry shifts of the generated
// header) to the working format. MAIN LOOP ONLY. Same rounding as above.
void robust_work_from_mantissas(const std::int32_t* interp, std::int32_t* work);

struct RobustState {
  std::int32_t a, b, x3, delta, d;   // z_p (predicted), formats above
  std::int32_t nu_d, nu_q;           // nu_prev (L nu, Q1.31 V pu)
  std::int32_t x5;                   // Q7.24 rad
  std::uint64_t theta;               // 2^-63 turn
};

class RobustLaw {
 public:
  void reset() { *this = RobustLaw{}; }

  // theta_hat at this period's sampling instant. Sensorless: the sensor angle is ignored.
  // CALLED IN INTERRUPT CONTEXT.
  fx::angle_q32 park_angle(fx::angle_q32 /*sensor_q32*/) const { return theta_q32(); }
  // step's LawOutput::theta_q32 is this same angle (theta_hat moves in commit only): the drive's
  // computation-delay advance needs no frame difference (drive/law_step.h).
  static constexpr bool kStepKeepsParkFrame = true;
  // Its command holds LawInput::i_brake_max_pu (the regenerative limit) on the q current it
  // predicts at k+2 (drive/law_step.h).
  static constexpr bool kLimitsBraking = true;

  // One PWM period (see top). in.gains: the working buffer of robust_schedule (must not be
  // null; if it is, the law outputs the feedforward only and integrates theta_hat at omega*).
  // Formats of control/law.h. Rounds to nearest, one rounding per output. Saturates when storing.
  // CALLED IN INTERRUPT CONTEXT.
  LawOutput step(const LawInput& in);

  // After the compare values are written: the state prediction z_p <- Az z_f + Bz [nu_prev; u3],
  // x5 and theta_hat advance, then nu_prev = v_applied - v_ff, the APPLIED (limited) voltage
  // (Q1.31 V pu, exact difference, saturates). `limited` is not needed (the observer sees what
  // was applied). Must follow every step, in the same ISR call. CALLED IN INTERRUPT CONTEXT.
  void commit(foc::DQ v_applied_pu, bool limited);

  fx::angle_q32 theta_q32() const { return static_cast<fx::angle_q32>(s_.theta >> 31U); }
  const RobustState& state() const { return s_; }
  // Tests: start from a given state.
  void set_state(const RobustState& s) { s_ = s; }
  // The feedforward of the last step (Q1.31 V pu) and the last u3 (Q15.16 rad/s).
  foc::DQ v_ff_pu() const { return v_ff_; }
  std::int32_t u3_Q16_radps() const { return u3_; }
  // The filtered state z_f of the last step (formats above).
  const std::int32_t* z_filtered() const { return zf_; }

 private:
  RobustState s_{0, 0, 0, 0, 0, 0, 0, 0, 0U};
  foc::DQ v_ff_{0, 0};
  std::int32_t u3_ = 0;
  std::int32_t w_hat_ = 0;           // p omega* + u3 of the last step (theta_hat's rate)
  const std::int32_t* g_ = nullptr;  // the gains of the last step (valid until its commit, same ISR call)
  std::int32_t zf_[5] = {0, 0, 0, 0, 0};
};

}  // namespace hinf::ctl
