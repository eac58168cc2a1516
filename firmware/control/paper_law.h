// The `paper` design as a fixed-point control law (control/law.h interface): the output-feedback
// H-infinity compensator (28)/(29) of Theorem 2, discretised by tools/hinf_gains, the current
// controllers (22)/(23) and the angle (30).
//
// Per PWM period k (Ts = the table's sample period, which must equal the PWM period):
//   y[k]   = (id, iq - i*)                          measured currents in the law's frame
//   n[k]   = (p xi2 xi3, -p xi1 xi3, 0)             bilinear terms of f(xi, t), held over the period
//   u[k]   = -Ku xi[k],  Ku = B2' P                  (29)
//   v_d    = L (-kd id - p iq w* + u_d)             (22)
//   v_q    = L ((p id + phi/L) w* + (R/L) i* - kq (iq - i*) + di*/dt + u_q)   (23)
// step() ends here (the ADC -> compare path); commit(), after the compare values are written:
//   theta[k+1] = theta[k] + Ts p (xi3[k] + w*[k])   (30), electrical angle (p = pole pairs)
//   xi[k+1] = Ad xi[k] + Bdy y[k] + Bdn n[k]         exact ZOH of (28)'s linear part (tool README)
// Ad, Bdy, Bdn, Ku come from the table interpolated at i* (control/gain_interp.h: value = mantissa *
// 2^-entry_shift), prepared for the ISR by paper_prepare_gains (below); LawInput::gains points to
// the prepared buffer. The law does not read P or Z (Ku holds B2' P); Bdn's third column
// multiplies n3 = 0 and is not read. y enters in Q1.31 per unit of I_base (units/per_unit.h).
// Scheduling: i* in A (the tables' grid variable); paper_grid_per_pu (paper_designs.h) converts.
//
// State formats (int32, SI, power-of-two scaling, so a table shift is only offset by constants):
//   xi1, xi2  A,      Q3.28  (raw * 2^-28 A;       +-8 A,     LSB 3.7e-9 A)
//   xi3       rad/s,  Q11.20 (raw * 2^-20 rad/s;   +-2048,    LSB 9.5e-7 rad/s), mechanical
//             (an estimated speed ERROR: <= 10.4 rad/s in the paper scenario; 2048 rad/s is 13x
//             the profile's top speed. 20 fractional bits, because (23) multiplies xi3 by
//             L P23 ~ 10.6 V per rad/s: 1 LSB = 10 uV.)
//   n1, n2    A rad/s, Q15.16;  u, and the current-loop terms kd id, kq (iq - i*): A/s, Q15.16
//   (|u| = 32768 A/s is L * 32768 A/s = 11.8 kV for L = 359 mH, 118 V for 3.59 mH: beyond any bus,
//   so the saturation at +-32768 A/s is always outside the voltage limit.)
//   theta     angle_q32 (electrical).
// Gains: the ISR reads a PREPARED buffer (paper_prepare_gains, main loop, after gain_interp): the
// 27 used entries re-ordered by row, [Ad_i1 Ad_i2 Ad_i3 Bdy_i1 Bdy_i2 Bdn_i1 Bdn_i2] (i = 1..3) and
// [Ku_i1 Ku_i2 Ku_i3] (i = 1, 2), each mantissa (Bdy: times I_base's mantissa, so y is read in
// per unit without a multiply in the ISR) shifted (rounded) to its row's common exponent:
// the smallest exact exponent of the row (table shift + input frac - output frac) minus 2 bits of
// headroom (compile-time constants). So a row is 3..7 exact 32x32 multiply-accumulates into int64
// (SMLAL; |m'| <= 2^28, |x| <= 2^31: 7 terms < 2^62, no overflow) and ONE rounding shift and
// saturation. The alignment drops low bits of a row's smaller entries: an entry changes by
// <= 0.5 LSB of the row's scale 2^-(row exponent), i.e. a term by <= 0.5 |x_raw| 2^-(row exponent)
// output LSB (the golden-model test measures it against the unaligned table).
//
// Configuration: a PaperConfig built at compile time (make_paper_config) from the design's motor
// constants and current gains (PaperDesign), the table's entry layout and shifts (PaperLayout),
// and the firmware's per-unit bases. The law is a class template on that constexpr config, so every
// shift and coefficient is a compile-time constant in the ISR (no run-time scale, no division, no
// floating point at run time).
#pragma once

#include <cstdint>

#include "control/feedforward.h"
#include "control/gain_table.h"
#include "control/law.h"
#include "fixed/angle.h"
#include "fixed/q.h"

namespace hinf::ctl {

// Which angle the law's dq frame uses: the estimate (30), or the sensor angle the drive passes
// (angle source `true`, for analysis of the compensator without the angle error).
enum class PaperAngleSource : std::uint8_t { estimated = 0U, sensor = 1U };

// The design's constants (COMPILE TIME, SI): the motor the table was made for and the current
// gains of (22)/(23). Must match the design file the table came from (tests check the shipped ones).
struct PaperDesign {
  double R_ohm, L_H, phi_Wb, F_Nms, J_kgm2, KT_NmPerA;
  int pole_pairs;
  double kd_radps, kq_radps;
};

// Where the blocks of a `paper`-family table are (first index of each, row-major; the generated
// header's kEntry_<name> constants), the table's entry shifts and sample period.
struct PaperLayout {
  std::uint16_t ad11, bdy11, bdn11, ku11;
  std::uint16_t entry_count;
  const std::int8_t* entry_shift;  // the table's kEntryShift (constexpr array)
  std::uint32_t sample_period_ns;
};

inline constexpr unsigned kPaperCurrentFrac = 28U;  // xi1, xi2: Q3.28 A
inline constexpr unsigned kPaperXi3Frac = 20U;      // xi3: Q11.20 rad/s
inline constexpr unsigned kPaperSpeedFrac = 16U;    // n (A rad/s), u (A/s), omega*: Q15.16

inline constexpr unsigned kPaperPreparedEntries = 27U;  // 3 rows x 7 (xi) + 2 rows x 3 (u)
inline constexpr std::uint16_t kPaperMaxEntries = 64U;  // largest table a configuration accepts (paper_schedule's buffer)

struct PaperConfig {
  std::uint16_t src[kPaperPreparedEntries];    // table entry of each prepared entry
  std::uint8_t align[kPaperPreparedEntries];   // right shift (rounded) of its mantissa, 0..62
  std::uint8_t s_row[5];                       // row exponents: xi1, xi2, xi3, u_d, u_q
  bool times_i_base[kPaperPreparedEntries];    // Bdy: mantissa * i_base.m (y is read in pu)
  FeedforwardCoeffs ff;             // motor coefficients of (22)/(23) (v_per_i, v_per_w, v_per_wi, v_per_di)
  Coef i_base;                      // I_base in A (folded into Bdy by paper_prepare_gains)
  Coef kd_per_pu, kq_per_pu;        // Q16 A/s per current pu: k I_base 2^16 / 2^31
  Coef dtheta_per_w;                // angle_q32 per Q16 rad/s (mechanical): p Ts 2^32 / (2 pi 2^16)
  int pole_pairs;
  bool ok;
};

// COMPILE TIME ONLY. f_pwm_Hz must equal 1 / the table's sample period (within 1 ns).
constexpr PaperConfig make_paper_config(const PaperDesign& d, const PaperLayout& t, double i_base_A, double v_base_V,
                                        double f_pwm_Hz) {
  constexpr int kI = static_cast<int>(kPaperCurrentFrac), kX3 = static_cast<int>(kPaperXi3Frac),
                kW = static_cast<int>(kPaperSpeedFrac);
  PaperConfig c{};
  // (No null test of t.entry_shift: it always names a generated array, and GCC under ASan does not
  // treat the address of a global compared with nullptr as a constant expression.)
  bool ok = t.ad11 + 9U <= t.entry_count && t.bdy11 + 6U <= t.entry_count &&
            t.bdn11 + 9U <= t.entry_count && t.ku11 + 6U <= t.entry_count && t.entry_count <= kPaperMaxEntries;
  if (!ok) return c;
  // exact exponent of each term: m * x_raw * 2^-(shift + fi - fo) in output LSBs
  int ex[kPaperPreparedEntries] = {};
  const int xf[3] = {kI, kI, kX3};
  unsigned k = 0U;
  const CoefBuild ib = make_coef(i_base_A);
  ok = ok && ib.ok;
  c.i_base = ib.c;
  int hr[kPaperPreparedEntries] = {};  // extra magnitude bits of the source (30 for m * i_base.m)
  auto put = [&](unsigned entry, int fi, int fo) {
    c.src[k] = static_cast<std::uint16_t>(entry);
    ex[k] = t.entry_shift[entry] + fi - fo;
    ++k;
  };
  // Bdy: y read as Q1.31 pu, y_A = raw * I_base 2^-31 = raw * i_base.m 2^-(31 + i_base.shift)
  auto put_y = [&](unsigned entry, int fo) {
    c.times_i_base[k] = true;
    hr[k] = 30;
    put(entry, 31 + static_cast<int>(ib.c.shift), fo);
  };
  for (unsigned i = 0; i < 3U; ++i) {
    for (unsigned j = 0; j < 3U; ++j) put(t.ad11 + 3U * i + j, xf[j], xf[i]);
    for (unsigned j = 0; j < 2U; ++j) put_y(t.bdy11 + 2U * i + j, xf[i]);
    for (unsigned j = 0; j < 2U; ++j) put(t.bdn11 + 3U * i + j, kW, xf[i]);  // Bdn columns 1, 2 (n3 = 0)
  }
  for (unsigned i = 0; i < 2U; ++i)
    for (unsigned j = 0; j < 3U; ++j) put(t.ku11 + 3U * i + j, xf[j], kW);
  const unsigned rb[6] = {0U, 7U, 14U, 21U, 24U, 27U};
  for (unsigned r = 0; r < 5U; ++r) {
    int lo = 1000;
    for (unsigned e = rb[r]; e < rb[r + 1U]; ++e) lo = ex[e] - hr[e] < lo ? ex[e] - hr[e] : lo;
    const int srow = lo - 2;  // 2 bits of headroom: |m'| <= 2^28
    ok = ok && srow >= 1 && srow <= 62;
    c.s_row[r] = static_cast<std::uint8_t>(srow >= 1 && srow <= 62 ? srow : 1);
    for (unsigned e = rb[r]; e < rb[r + 1U]; ++e) {
      const int a = ex[e] - srow;  // >= hr + 2: |m'| <= 2^28
      ok = ok && a >= 0 && a <= 62;
      c.align[e] = static_cast<std::uint8_t>(a >= 0 && a <= 62 ? a : 0);
    }
  }
  c.ff = make_feedforward_coeffs(FeedforwardParams{d.R_ohm, d.L_H, d.phi_Wb, d.F_Nms, d.J_kgm2, d.KT_NmPerA, d.pole_pairs,
                                                   i_base_A, v_base_V});
  const double ts = 1.0 / f_pwm_Hz;
  const CoefBuild b[4] = {
      ib,
      make_coef(d.kd_radps * i_base_A / 32768.0),
      make_coef(d.kq_radps * i_base_A / 32768.0),
      make_coef(static_cast<double>(d.pole_pairs) * ts * 4294967296.0 / (6.283185307179586476925286766559 * 65536.0)),
  };
  for (const CoefBuild& x : b) ok = ok && x.ok;
  c.kd_per_pu = b[1].c;
  c.kq_per_pu = b[2].c;
  c.dtheta_per_w = b[3].c;
  c.pole_pairs = d.pole_pairs;
  const double dt = ts * 1e9 - static_cast<double>(t.sample_period_ns);
  c.ok = ok && c.ff.ok && d.pole_pairs >= 1 && dt < 1.0 && dt > -1.0;
  return c;
}

// MAIN LOOP (after gain_interp, before publishing the buffer the ISR reads): interpolated table
// entries -> the law's prepared buffer out[kPaperPreparedEntries] (see top). Rounds to nearest
// (ties up); cannot overflow (|result| <= 2^28 by the alignment).
void paper_prepare_gains(const PaperConfig& c, const std::int32_t* interpolated, std::int32_t* out);

// MAIN LOOP: the prepared buffer out[kPaperPreparedEntries] at the scheduling point x_grid (i* in
// the table's grid units: ctl::apply(i*, paper_grid_per_pu(...)), paper_designs.h): `table`, the
// verified table the configuration was made for (its layout), interpolated (gain_interp)
// and prepared (paper_prepare_gains). compensator = false is the paper's Fig. 3 (design
// paper_without_hinf): the Ku rows are zeroed, so u = -Ku xi = 0 while xi and (30) still run.
// Rounds as gain_interp and paper_prepare_gains; cannot overflow.
void paper_schedule(const PaperConfig& c, const GainTable& table, std::int32_t x_grid, bool compensator, std::int32_t* out);

namespace paper_detail {
// int64 row sum with exponent s -> int32: round to nearest (ties up), saturates.
// CALLED IN INTERRUPT CONTEXT.
inline std::int32_t row(std::int64_t acc, unsigned s) { return fx::sat_q31(fx::rshift_round(acc, s)); }
// x * c -> int64 without saturation: round(x m / 2^shift). CALLED IN INTERRUPT CONTEXT.
inline std::int64_t mulc(std::int32_t x, Coef c) { return fx::rshift_round(std::int64_t{x} * c.m, c.shift); }
// m * x exact (SMLAL operand). CALLED IN INTERRUPT CONTEXT.
inline std::int64_t mx(std::int32_t m, std::int32_t x) { return std::int64_t{m} * x; }
}  // namespace paper_detail

template <const PaperConfig& C>
class PaperLaw {
  static_assert(C.ok, "paper law configuration: table shifts, coefficients or sample period do not fit");

 public:
  // Back to xi = 0, theta = 0 (entering RUN). Keeps the angle source.
  void reset() {
    xi1_ = xi2_ = xi3_ = 0;
    theta_q32_ = frame_q32_ = 0U;
  }
  // MAIN LOOP, drive idle.
  void set_angle_source(PaperAngleSource s) { src_ = s; }
  // CALLED IN INTERRUPT CONTEXT. The frame angle of this period: theta (30) or the sensor angle.
  fx::angle_q32 park_angle(fx::angle_q32 sensor_q32) {
    frame_q32_ = src_ == PaperAngleSource::sensor ? sensor_q32 : theta_q32_;
    return frame_q32_;
  }
  // CALLED IN INTERRUPT CONTEXT. Formats of law.h and the top of this file; in.gains is the
  // PREPARED buffer (paper_prepare_gains). Rounds to nearest (once per row and per voltage term);
  // saturates. in.gains == nullptr: no compensator (u = 0, xi held), (22)/(23) only.
  LawOutput step(const LawInput& in);
  // After the compare values are written (off the ADC -> compare path): the angle (30) and the
  // state update xi[k+1] = Ad xi + Bdy y + Bdn n (28) with step's y and gains ((28) is driven by
  // the measured currents only: the applied voltage is not needed). Must follow every step, in the same ISR
  // call (the gains are valid only there). Rounds to nearest once per row; saturates.
  // CALLED IN INTERRUPT CONTEXT.
  void commit(foc::DQ, bool);

  // State (tests, probes): xi1, xi2 Q3.28 A; xi3 Q11.20 rad/s; theta angle_q32.
  std::int32_t xi1_Q28_A() const { return xi1_; }
  std::int32_t xi2_Q28_A() const { return xi2_; }
  std::int32_t xi3_Q20_radps() const { return xi3_; }
  fx::angle_q32 theta_hat_q32() const { return theta_q32_; }
  // Tests only: sets the state (e.g. to run one step from a given state).
  void set_state(std::int32_t xi1, std::int32_t xi2, std::int32_t xi3, fx::angle_q32 theta) {
    xi1_ = xi1;
    xi2_ = xi2;
    xi3_ = xi3;
    theta_q32_ = theta;
  }

 private:
  std::int32_t xi1_ = 0, xi2_ = 0, xi3_ = 0;
  std::int32_t y1_ = 0, y2_ = 0;         // step's y (Q1.31 pu) for its commit
  std::int32_t w_hat_ = 0;               // step's xi3 + w* (Q16 rad/s mechanical): theta's rate
  const std::int32_t* g_ = nullptr;      // step's gains, valid until its commit (same ISR call)
  fx::angle_q32 theta_q32_ = 0U, frame_q32_ = 0U;
  PaperAngleSource src_ = PaperAngleSource::estimated;
};

// CALLED IN INTERRUPT CONTEXT.
template <const PaperConfig& C>
LawOutput PaperLaw<C>::step(const LawInput& in) {
  using paper_detail::mulc;
  using paper_detail::mx;
  constexpr unsigned kX3 = kPaperXi3Frac, kW = kPaperSpeedFrac;
  const std::int32_t x1 = xi1_, x2 = xi2_, x3 = xi3_;
  const std::int32_t w = in.ref.omega_Q16_radps;
  const fx::q31 eq_pu = fx::sub_sat(in.i_meas_pu.q, in.i_ref.i_ref_pu);
  // A/s terms of (22)/(23), Q16 (int64, unsaturated): -kd id + u_d;  -kq (iq - i*) + di*/dt + u_q
  std::int64_t ud = -mulc(in.i_meas_pu.d, C.kd_per_pu);
  std::int64_t uq = std::int64_t{in.i_ref.di_ref_Q16_Aps} - mulc(eq_pu, C.kq_per_pu);
  const std::int32_t* g = in.gains;
  if (g != nullptr) {
    // u = -Ku xi (29), rows 4, 5 of the prepared buffer
    ud -= fx::rshift_round(mx(g[21], x1) + mx(g[22], x2) + mx(g[23], x3), C.s_row[3]);
    uq -= fx::rshift_round(mx(g[24], x1) + mx(g[25], x2) + mx(g[26], x3), C.s_row[4]);
  }
  // (28)'s y = (id, iq - i*) in Q1.31 pu for commit
  y1_ = in.i_meas_pu.d;
  y2_ = eq_pu;
  g_ = g;
  // (22)/(23) as v = R i* + phi p w* + L p w* (-iq, id) + L (A/s terms): the A/s terms are
  // saturated to Q16 (+-32768 A/s, beyond any bus: see top) and scaled by L once (v_per_di); each
  // voltage is summed exactly in int64 and saturated ONCE (a term may exceed 1 pu, the sum not).
  const std::int64_t v_d = -mulc(w_times_i(w, in.i_meas_pu.q), C.ff.v_per_wi) + mulc(fx::sat_q31(ud), C.ff.v_per_di);
  const std::int64_t v_q = mulc(in.i_ref.i_ref_pu, C.ff.v_per_i) + mulc(w, C.ff.v_per_w) +
                           mulc(w_times_i(w, in.i_meas_pu.d), C.ff.v_per_wi) + mulc(fx::sat_q31(uq), C.ff.v_per_di);
  // (30) with xi3[k]: theta += Ts p (xi3 + w*), xi3 rounded to Q16 (<= 7.6e-10 rad per period);
  // the electrical frame speed for the drive's computation-delay advance
  const std::int32_t w_hat = fx::add_sat(fx::shr_round(x3, kX3 - kW), w);
  w_hat_ = w_hat;  // theta advances in commit
  const std::int32_t w_frame = src_ == PaperAngleSource::sensor ? in.omega_meas_Q16_radps : w_hat;
  return LawOutput{foc::DQ{fx::sat_q31(v_d), fx::sat_q31(v_q)}, frame_q32_, fx::sat_q31(std::int64_t{w_frame} * C.pole_pairs)};
}

// CALLED IN INTERRUPT CONTEXT.
template <const PaperConfig& C>
void PaperLaw<C>::commit(foc::DQ, bool) {
  using paper_detail::mx;
  using paper_detail::row;
  constexpr unsigned kI = kPaperCurrentFrac, kX3 = kPaperXi3Frac, kW = kPaperSpeedFrac;
  theta_q32_ = fx::angle_add(theta_q32_, apply(w_hat_, C.dtheta_per_w));  // (30)
  const std::int32_t* g = g_;
  if (g == nullptr) return;  // no compensator: xi held
  g_ = nullptr;
  const std::int32_t x1 = xi1_, x2 = xi2_, x3 = xi3_, y1 = y1_, y2 = y2_;
  // xi[k+1] = Ad xi + Bdy y + Bdn n: y = (id, iq - i*) in Q1.31 pu (I_base is in Bdy');
  // n Q16 A rad/s = p (Q28 * Q20 >> 32), rounded; |x x'| >> 32 < 2^30, so p = 1 cannot overflow
  static_assert(kI + kX3 - kW == 32U, "n is the rounded high word of the product");
  const auto hi = [](std::int64_t v) { return static_cast<std::int32_t>(fx::rshift_round(v, 32U)); };
  std::int32_t n1 = hi(mx(x2, x3)), n2 = -hi(mx(x1, x3));
  if (C.pole_pairs != 1) {
    n1 = fx::sat_q31(std::int64_t{n1} * C.pole_pairs);
    n2 = fx::sat_q31(std::int64_t{n2} * C.pole_pairs);
  }
  xi1_ = row(mx(g[0], x1) + mx(g[1], x2) + mx(g[2], x3) + mx(g[3], y1) + mx(g[4], y2) + mx(g[5], n1) + mx(g[6], n2), C.s_row[0]);
  xi2_ = row(mx(g[7], x1) + mx(g[8], x2) + mx(g[9], x3) + mx(g[10], y1) + mx(g[11], y2) + mx(g[12], n1) + mx(g[13], n2), C.s_row[1]);
  xi3_ = row(mx(g[14], x1) + mx(g[15], x2) + mx(g[16], x3) + mx(g[17], y1) + mx(g[18], y2) + mx(g[19], n1) + mx(g[20], n2), C.s_row[2]);
}

}  // namespace hinf::ctl
