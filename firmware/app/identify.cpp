// Motor identification, main loop (identify.h). The steps, each one ISR window (drive/ident.h):
//
//  R    voltage along theta = 0 (the rotor aligns to it): probes until the current is near 0.3 A
//       (held 0.3 s: the rotor turns at a low current), then 1 A, a 1 s hold (a heavy, lightly
//       damped rotor settles), then four levels 1.0, 0.8, 0.6, 0.4 A.
//       v = R i + v0 by least squares: the slope is R, the intercept v0 the inverter's voltage
//       error (dead time), the slope's standard error the uncertainty.
//  L    a +-A square wave on the d axis (half period 4 periods), then on the q axis (1 period: the
//       rotor's shake from the q ripple's torque falls as 1/f^2), on the 1 A bias. Exact discrete
//       model of the RL circuit with the one-period delay, i_n = a i_(n-1) + (1 - a)(v_(n-2) - e)/R;
//       correlated with the wave's sign s (zero mean, so the constant e drops out):
//       1 - a = sum s di / (sum s v / R - sum s i), L = R Ts / -ln a. A first pass with a small A
//       sizes the wave for 0.1 A of ripple; two half windows, their half difference the
//       uncertainty. |Ld - Lq| > 5 % of the mean: salient.
//  phi, F, J   I/f: 1.4 A along the d axis of a frame turning at a ramped speed (current PI from
//       R, L at 300 Hz, v_q feedforward w (phi + L I) once phi is known, the voltage dithered as in
//       the voltage steps). In the frame the back-EMF is E = v - R i - j w L_eff i =
//       w_r phi (sin d + j cos d), d the rotor's lag, w_r its electrical speed, and the torque
//       1.5 p phi (i_d sin d + i_q cos d) = J dw_m/dt + F w_m (so E_par is taken as the
//       torque-equivalent E_par + E_perp i_q / i_d, scaled to the reference current). Constant
//       speeds wa = 20, wb = 40 rad/s (electrical; rough phi and F; the rotor must follow, else
//       "does not turn"), then wc (friction at 50 % of the torque, the ramps' top within 85 % of
//       the voltage limit) and wc / 2, 2 s of settling and two half windows each: F from
//       E_par(wc) - E_par(wc/2) (R and the inverter error cancel), phi from E_perp and F. J from a
//       ramp up and a ramp down through the same speeds wc/2 .. wc (lead-ins from 0.2 wc and
//       1.2 wc), E_par = c0 + w_r (+-J a_m + F w_m) / (1.5 p I) with w_r the frame's speed less the
//       lag's rate F a_m / (1.5 p phi I cos d); a second pass with a faster ramp when J is small;
//       the two ramps' half difference the uncertainty.
//
// Arithmetic: block floating point (fixed/bfp.h), SI units; the ISR's sums are int64 in the
// formats of drive/ident_state.h. MAIN LOOP only.
#include "app/identify.h"

#include <atomic>
#include <cstdint>

#include "app/app_state.h"
#include "app/executor.h"
#include "app/text_line.h"
#include "board/board_config.h"
#include "drive/ident_state.h"
#include "fixed/bfp.h"
#include "units/per_unit.h"

namespace hinf::app {
namespace {

using drive::IdentCmd;
using drive::IdentMode;
using drive::IdentSums;
using fx::Bfp;
using fx::bfp;
using fx::bfp_add;
using fx::bfp_const;
using fx::bfp_div;
using fx::bfp_mul;
using fx::bfp_sign;
using fx::bfp_sub;
using Out = TextLine;

// A constant as Bfp, evaluated at compile time (a constexpr local: no floating point at run time).
#define KB(x) ([]() { constexpr Bfp k_ = bfp_const(x); return k_; }())

constexpr double kTwoPi = 6.283185307179586476925286766559;
constexpr double kTs = 1.0 / board::f_pwm_Hz;
// Conversions of the ISR's raw values (compile time).
constexpr Bfp kAPerRaw = bfp_const(pu::kIBase_A / 2147483648.0);            // Q1.31 pu -> A
constexpr Bfp kVPerRaw = bfp_const(pu::kVBase_V / 2147483648.0);            // Q1.31 pu -> V
constexpr Bfp kAPerRaw16 = bfp_const(pu::kIBase_A / 32768.0);               // (Q1.31 >> 16) -> A
constexpr Bfp kRadpsPerW = bfp_const(256.0 * kTwoPi / 4294967296.0 / kTs);  // frame step / 256 -> rad/s
constexpr Bfp kWQ16PerRadps = bfp_const(kTs * 281474976710656.0 / kTwoPi);  // rad/s -> angle_q32 per period * 2^16
constexpr Bfp kTsB = bfp_const(kTs);
constexpr Bfp kPuPerA = bfp_const(2147483648.0 / pu::kIBase_A);
constexpr Bfp kPuPerV = bfp_const(2147483648.0 / pu::kVBase_V);
constexpr Bfp kOhmToPu = bfp_const(pu::kIBase_A / pu::kVBase_V);  // ohm -> pu V / pu A
constexpr Bfp kBusVPerCount = bfp_const(board::bus_V_per_count);

constexpr int kLevels = 4;
constexpr Bfp kLevelB[kLevels] = {bfp_const(1.0), bfp_const(0.8), bfp_const(0.6), bfp_const(0.4)};  // A
constexpr double kISpinA = 1.4;  // A: torque for speed (back-EMF) against friction, below i_max with the ripple
// half wave of the injection: d 4 periods (2.5 kHz); q 1 period (10 kHz), where the torque the q
// ripple makes shakes the rotor and its back-EMF would read as inductance (down as 1/f^2)
constexpr std::uint8_t kInjHalfLog2[2] = {2U, 0U};
constexpr double kWaRadps = 20.0, kAccel0Radps2 = 60.0, kSpinWcRadps = kTwoPi * 300.0;

enum class Step : std::uint8_t {
  idle,
  wait_state,  // the offset calibration in progress
  r_probe,
  r_hold,
  r_level,
  l_pass1,
  l_half_a,
  l_half_b,
  spin_a,      // const wa (two halves: spin_a, spin_a2)
  spin_a2,
  spin_b,
  spin_b2,
  spin_c,
  spin_c2,
  spin_h,
  spin_h2,
  j_lead,      // down to w_lo
  j_up,        // w_lo -> wc, summed from wc/2
  j_over,      // wc -> w_hi
  j_down,      // w_hi -> wc/2, summed from wc
  spin_stop,   // down to 0
  done,
};
constexpr int kStepsTotal = static_cast<int>(Step::done);

// Means of one window in SI units.
struct Window {
  Bfp v_d, v_q, i_d, i_q;  // V, A
  Bfp wi_d, wi_q, w, w2;   // spin: mean of w i_d, w i_q (rad/s A), w (rad/s), w^2
  Bfp n;
};

struct Run {
  Step step = Step::idle;
  int p = 1;
  int probes = 0, level = 0, axis = 0, j_pass = 0;
  bool aligned = false;
  Bfp v_bus_V;
  Bfp v_try_V;
  Bfp lv_v[kLevels], lv_i[kLevels];
  Bfp R, L_axis_pass1, inj_V, L_half[2], L_dq[2], dL_dq[2];
  Window ws[2];  // the two halves of a constant-speed window
  Bfp w_a, w_b, w_c, w_h, w_lo, w_hi;  // electrical rad/s
  Bfp phi_rough, F_rough;
  Bfp epar_c[2], eperp_c[2], epar_h[2], w_c_meas, w_h_meas;
  Window up, down;
  std::int64_t w_now_Q16 = 0, accel_J_Q16 = 0;
  Bfp accel_J;  // rad/s^2 electrical
  Bfp kp_pu, ki_pu, ff_q_pu;
  Bfp L_eff;
  IdentResult res;
};

Run g_run;
IdentResult g_result;


// value with 5 significant digits, "d.dddde+XX"
Out& sci(Out& o, Bfp v) {
  std::int32_t d = 0;
  int e10 = 0;
  fx::bfp_decimal(v, 5, d, e10);
  if (d == 0) return o.s("0");
  if (d < 0) o.s("-"), d = -d;
  const int e = e10 + 4;
  o.i(d / 10000).s(".");
  const std::int32_t f = d % 10000;
  if (f < 1000) o.s("0");
  if (f < 100) o.s("0");
  if (f < 10) o.s("0");
  o.i(f).s(e < 0 ? "e-" : "e+");
  const int ae = e < 0 ? -e : e;
  if (ae < 10) o.s("0");
  return o.i(ae);
}

Window means(const IdentSums& s) {
  Window w;
  w.n = bfp(s.n);
  auto mean = [&](std::int64_t sum, Bfp k) { return bfp_div(bfp_mul(bfp(sum), k), w.n); };
  w.v_d = mean(s.v[0], kVPerRaw);
  w.v_q = mean(s.v[1], kVPerRaw);
  w.i_d = mean(s.i[0], kAPerRaw);
  w.i_q = mean(s.i[1], kAPerRaw);
  w.wi_d = mean(s.a, bfp_mul(kRadpsPerW, kAPerRaw16));
  w.wi_q = mean(s.b, bfp_mul(kRadpsPerW, kAPerRaw16));
  w.w = mean(s.c, kRadpsPerW);
  w.w2 = mean(s.w2, bfp_mul(kRadpsPerW, kRadpsPerW));
  return w;
}

std::int32_t to_pu_V(Bfp v) { return static_cast<std::int32_t>(fx::sat_q31(fx::bfp_to_fixed(bfp_mul(v, kPuPerV), 0))); }
std::int32_t to_pu_A(Bfp i) { return static_cast<std::int32_t>(fx::sat_q31(fx::bfp_to_fixed(bfp_mul(i, kPuPerA), 0))); }
std::int64_t to_wQ16(Bfp w) { return fx::bfp_to_fixed(bfp_mul(w, kWQ16PerRadps), 0); }
// a positive gain as a Coef (mantissa 30 bits, shift 1..62); false if out of that range
bool to_coef(Bfp g, ctl::Coef& c) {
  if (g.m <= 0 || -g.e < 1 || -g.e > 62) return false;
  c = ctl::Coef{g.m, static_cast<std::uint8_t>(-g.e)};
  return true;
}

void post(App& a, const IdentCmd& c) {
  drive::Ident& id = a.drive.ident;
  id.cmd = c;
  const auto s = static_cast<std::uint8_t>(id.cmd_seq.load(std::memory_order_relaxed) + 1U);
  id.cmd_seq.store(s, std::memory_order_release);
}
bool window_done(const App& a) {
  const drive::Ident& id = a.drive.ident;
  return id.done_seq.load(std::memory_order_acquire) == id.cmd_seq.load(std::memory_order_relaxed);
}

IdentCmd voltage_cmd(const Run& r, Bfp v_d, std::uint32_t settle, std::uint32_t window) {
  IdentCmd c;
  c.mode = IdentMode::voltage;
  c.v_pu = foc::DQ{to_pu_V(v_d), 0};
  // dither step: 1/8 of a compare tick at the measured bus (v_bus / arr per tick)
  c.dither_pu = to_pu_V(bfp_div(r.v_bus_V, bfp(8 * 4250)));
  c.settle_periods = settle;
  c.window_periods = window;
  return c;
}

IdentCmd spin_cmd(const Run& r, Bfp w_target, Bfp accel, std::uint32_t settle, std::uint32_t window) {
  IdentCmd c;
  c.mode = IdentMode::spin;
  c.v_pu = foc::DQ{to_pu_V(r.lv_v[0]), 0};
  c.i_ref_pu = to_pu_A(KB(kISpinA));
  c.dither_pu = to_pu_V(bfp_div(r.v_bus_V, bfp(8 * board::pwm_arr_ticks)));
  to_coef(r.kp_pu, c.kp);
  to_coef(r.ki_pu, c.ki_ts16);
  to_coef(r.ff_q_pu, c.ff_q);  // 0 (no feedforward) until the rough flux is known
  c.w_target_Q16 = to_wQ16(w_target);
  const std::int64_t acc = to_wQ16(bfp_mul(accel, kTsB));
  c.accel_Q16 = acc > 0 ? acc : 1;
  c.settle_periods = settle;
  c.window_periods = window;
  return c;
}

void fail(App& a, const char* what) {
  g_result = IdentResult{};
  g_run.step = Step::idle;
  exec_stop(a);
  Out().s("err identify: ").s(what).s(" (nothing written)").send();
}

void progress(const char* what) { Out().s("identify: ").s(what).send(); }
// "identify: <what> <k1> <v1> [<k2> <v2>]"
void progress_vals(const char* what, const char* k1, Bfp v1, const char* k2 = nullptr, Bfp v2 = Bfp{}) {
  Out o;
  o.s("identify: ").s(what).s(" ").s(k1).s(" ");
  sci(o, v1);
  if (k2) sci(o.s(" ").s(k2).s(" "), v2);
  o.send();
}

void result_line(const char* key, Bfp v, Bfp u) {
  Out o;
  o.s("identify result ").s(key).s(" ");
  sci(o, v).s(" +- ");
  sci(o, fx::bfp_abs(u)).send();
}

// exp(-y) for 0 <= y <= 1: Taylor series, 24 terms (truncation < 1e-23).
Bfp exp_neg(Bfp y) {
  Bfp term = bfp(1), sum = bfp(1);
  for (int k = 1; k < 24; ++k) {
    term = bfp_div(bfp_mul(term, fx::bfp_neg(y)), bfp(k));
    sum = bfp_add(sum, term);
  }
  return sum;
}

// E_par, E_perp (V) of a window: v - R i -+ w L_eff i (drive/ident.h frame, i_ref on d). The
// sampled-data circuit (a voltage held per period, placed at the interval's mean angle, the current
// sampled at its end) turns at speed w like R + j w L_eff with L_eff = (R Ts / 2) coth(R Ts / 2L):
// L when L / R >> Ts, R Ts / 2 when the current settles within a period.
void emf(const Run& r, const Window& w, Bfp& par, Bfp& perp) {
  const Bfp L = r.L_eff;
  par = bfp_add(bfp_sub(w.v_d, bfp_mul(r.R, w.i_d)), bfp_mul(L, w.wi_q));
  perp = bfp_sub(bfp_sub(w.v_q, bfp_mul(r.R, w.i_q)), bfp_mul(L, w.wi_d));
  // the torque is 1.5 p (E_par i_d + E_perp i_q) / w: a q current the loop leaves (ramps) carries
  // part of it, so E_par is taken as the torque-equivalent E_par + E_perp i_q / i_d
  par = bfp_add(par, bfp_div(bfp_mul(perp, w.i_q), w.i_d));
  // scaled to the reference current (the torque is 1.5 p phi i_d sin d: the d loop's ramp lag
  // changes i_d by up to ~1 %, which moves E_par as much as the inertia's torque does)
  par = bfp_div(bfp_mul(par, w.i_d), KB(kISpinA));
}

// Least-squares line v = R i + v0 through the levels; R's standard error.
void fit_r(Run& r) {
  Bfp sx, sy;
  for (int k = 0; k < kLevels; ++k) sx = bfp_add(sx, r.lv_i[k]), sy = bfp_add(sy, r.lv_v[k]);
  const Bfp n = bfp(kLevels);
  const Bfp mx = bfp_div(sx, n), my = bfp_div(sy, n);
  Bfp sxx, sxy;
  for (int k = 0; k < kLevels; ++k) {
    const Bfp dx = bfp_sub(r.lv_i[k], mx), dy = bfp_sub(r.lv_v[k], my);
    sxx = bfp_add(sxx, bfp_mul(dx, dx));
    sxy = bfp_add(sxy, bfp_mul(dx, dy));
  }
  r.R = bfp_div(sxy, sxx);
  const Bfp v0 = bfp_sub(my, bfp_mul(r.R, mx));
  Bfp sse;
  for (int k = 0; k < kLevels; ++k) {
    const Bfp e = bfp_sub(r.lv_v[k], bfp_add(bfp_mul(r.R, r.lv_i[k]), v0));
    sse = bfp_add(sse, bfp_mul(e, e));
  }
  r.res.R_ohm = r.R;
  r.res.v0_V = v0;
  r.res.dR_ohm = fx::bfp_sqrt(bfp_div(bfp_div(sse, bfp(kLevels - 2)), sxx));
}

// L of an injection window: 1 - a = A / (B / R_pu - C), L = R Ts / -ln(a).
bool l_of(const Run& r, const IdentSums& s, Bfp& L) {
  const Bfp Rpu = bfp_mul(r.R, kOhmToPu);
  const Bfp den = bfp_sub(bfp_div(bfp(s.b), Rpu), bfp(s.c));
  const Bfp c = bfp_div(bfp(s.a), den);
  if (bfp_sign(c) <= 0 || !fx::bfp_lt(c, KB(0.9))) return false;
  const Bfp ln_a = fx::bfp_ln(bfp_sub(bfp(1), c));  // < 0
  L = bfp_div(bfp_mul(r.R, kTsB), fx::bfp_neg(ln_a));
  return true;
}

IdentCmd inject_cmd(const Run& r, Bfp amp_V, std::uint32_t settle, std::uint32_t window) {
  IdentCmd c = voltage_cmd(r, r.lv_v[0], settle, window);
  c.mode = IdentMode::inject;
  c.inj_pu = to_pu_V(amp_V);
  c.inj_axis = static_cast<std::uint8_t>(r.axis);
  c.inj_half_log2 = kInjHalfLog2[r.axis];
  return c;
}

// periods for the ISR's ramp (w += accel per period) to cover dw
std::uint32_t ramp_periods(Bfp dw, std::int64_t accel_Q16) {
  const std::int64_t d = to_wQ16(fx::bfp_abs(dw));
  return static_cast<std::uint32_t>((d + accel_Q16 - 1) / accel_Q16);
}

constexpr std::uint32_t periods(double s) { return static_cast<std::uint32_t>(s * board::f_pwm_Hz + 0.5); }

void start_spin_window(App& a, Run& r, Bfp w_target, Step next) {
  // ramp at the start rate, then 2 s for the rotor's swing to decay, then the first half
  const std::int64_t acc = to_wQ16(bfp_mul(KB(kAccel0Radps2), kTsB));
  const Bfp dw = bfp_sub(w_target, bfp_div(bfp(r.w_now_Q16), kWQ16PerRadps));
  post(a, spin_cmd(r, w_target, KB(kAccel0Radps2), ramp_periods(dw, acc) + periods(2.0), periods(0.35)));
  r.w_now_Q16 = to_wQ16(w_target);
  r.step = next;
}

// One step: the window of r.step is complete; compute and post the next. false: failed (reported).
bool advance(App& a, Run& r) {
  const IdentSums s = a.drive.ident.sums;
  switch (r.step) {
    case Step::wait_state: {
      r.v_bus_V = bfp_mul(bfp(a.drive.record.measured.v_bus_counts), kBusVPerCount);
      r.v_try_V = KB(0.25);
      r.probes = 0;
      progress("resistance: probing for 1 A");
      post(a, voltage_cmd(r, r.v_try_V, periods(0.05), 512U));
      r.step = Step::r_probe;
      return true;
    }
    case Step::r_probe: {
      const Window w = means(s);
      // 0.3 A first, held 0.3 s: the rotor turns to theta = 0 at a low current (from up to pi
      // away its swing's back-EMF would add to the 1 A), then 1 A
      const Bfp target = r.aligned ? kLevelB[0] : KB(0.3);
      ++r.probes;
      const Bfp v_max = bfp_mul(r.v_bus_V, KB(0.5));
      if (fx::bfp_lt(w.i_d, KB(0.1))) {
        r.v_try_V = bfp_mul(r.v_try_V, bfp(4));
        if (fx::bfp_lt(v_max, r.v_try_V) || r.probes > 8) {
          fail(a, "resistance: less than 0.1 A at half the bus voltage (open phase or no motor)");
          return false;
        }
      } else {
        const Bfp ratio = bfp_div(w.i_d, target);
        if (fx::bfp_lt(KB(0.95), ratio) && fx::bfp_lt(ratio, KB(1.05))) {
          if (!r.aligned) {
            r.aligned = true;
            r.probes = 0;
            post(a, voltage_cmd(r, r.v_try_V, periods(0.3), 512U));
            return true;
          }
          post(a, voltage_cmd(r, r.v_try_V, periods(1.0), 256U));
          r.step = Step::r_hold;
          return true;
        }
        r.v_try_V = bfp_div(bfp_mul(r.v_try_V, target), w.i_d);
        if (fx::bfp_lt(v_max, r.v_try_V) || r.probes > 8) {
          fail(a, "resistance: 1 A needs more than half the bus voltage");
          return false;
        }
      }
      post(a, voltage_cmd(r, r.v_try_V, periods(0.05), 512U));
      return true;
    }
    case Step::r_hold:
    case Step::r_level: {
      const Window w = means(s);
      if (r.step == Step::r_level) {
        r.lv_v[r.level] = w.v_d;
        r.lv_i[r.level] = w.i_d;
        ++r.level;
      } else {
        r.level = 0;
      }
      if (r.level == kLevels) {
        fit_r(r);
        if (bfp_sign(r.R) <= 0 || fx::bfp_lt(bfp_mul(r.R, KB(0.05)), r.res.dR_ohm)) {
          fail(a, "resistance: the levels do not lie on a line (R <= 0 or its error above 5 %)");
          return false;
        }
        progress_vals("resistance", "R_ohm", r.R, "v0_V", r.res.v0_V);
        progress("inductance: d axis");
        r.axis = 0;
        post(a, inject_cmd(r, bfp_mul(r.R, KB(0.05)), periods(0.02), 4096U));
        r.step = Step::l_pass1;
        return true;
      }
      // next level: the voltage scaled by the last level's v / i
      const Bfp target = kLevelB[r.level];
      const Bfp v = bfp_div(bfp_mul(w.v_d, target), w.i_d);
      post(a, voltage_cmd(r, v, periods(0.06), 4096U));
      r.step = Step::r_level;
      return true;
    }
    case Step::l_pass1: {
      if (!l_of(r, s, r.L_axis_pass1)) {
        fail(a, "inductance: no response to the injected voltage");
        return false;
      }
      // amplitude for 0.1 A of ripple: A ~ 0.1 (R + 2 L / (M Ts))
      const Bfp z = bfp_add(r.R, bfp_div(bfp_mul(bfp(2), r.L_axis_pass1), bfp_mul(bfp(1 << kInjHalfLog2[r.axis]), kTsB)));
      r.inj_V = bfp_mul(z, KB(0.1));
      const Bfp cap = bfp_mul(r.v_bus_V, KB(0.15));
      if (fx::bfp_lt(cap, r.inj_V)) r.inj_V = cap;
      post(a, inject_cmd(r, r.inj_V, periods(0.02), 4096U));
      r.step = Step::l_half_a;
      return true;
    }
    case Step::l_half_a:
    case Step::l_half_b: {
      const int h = r.step == Step::l_half_a ? 0 : 1;
      if (!l_of(r, s, r.L_half[h])) {
        fail(a, "inductance: no response to the injected voltage");
        return false;
      }
      if (h == 0) {
        post(a, inject_cmd(r, r.inj_V, 0U, 4096U));
        r.step = Step::l_half_b;
        return true;
      }
      r.L_dq[r.axis] = bfp_mul(bfp_add(r.L_half[0], r.L_half[1]), KB(0.5));
      r.dL_dq[r.axis] = bfp_mul(bfp_sub(r.L_half[0], r.L_half[1]), KB(0.5));
      progress_vals(r.axis == 0 ? "inductance d" : "inductance q", "L_H", r.L_dq[r.axis], "pass1_L_H", r.L_axis_pass1);
      if (r.axis == 0) {
        progress("inductance: q axis");
        r.axis = 1;
        post(a, inject_cmd(r, bfp_mul(r.R, KB(0.05)), periods(0.02), 4096U));
        r.step = Step::l_pass1;
        return true;
      }
      r.res.Ld_H = r.L_dq[0];
      r.res.dLd_H = r.dL_dq[0];
      r.res.Lq_H = r.L_dq[1];
      r.res.dLq_H = r.dL_dq[1];
      const Bfp Lm = bfp_mul(bfp_add(r.L_dq[0], r.L_dq[1]), KB(0.5));
      r.res.salient = fx::bfp_lt(bfp_mul(Lm, KB(0.05)), fx::bfp_abs(bfp_sub(r.L_dq[0], r.L_dq[1])));
      // current PI of the spin: kp = L wc, ki = R wc (pole-zero cancellation), per unit
      r.kp_pu = bfp_mul(bfp_mul(Lm, KB(kSpinWcRadps)), kOhmToPu);
      r.ki_pu = bfp_mul(bfp_mul(bfp_mul(r.R, KB(kSpinWcRadps * kTs * 65536.0)), kOhmToPu), bfp(1));
      ctl::Coef t;
      if (!to_coef(r.kp_pu, t) || !to_coef(r.ki_pu, t)) {
        fail(a, "spin: current-loop gains out of range");
        return false;
      }
      {
        const Bfp y = bfp_div(bfp_mul(r.R, kTsB), Lm);  // R Ts / L (< 1 for every motor L > R Ts)
        const Bfp a_y = exp_neg(y);
        r.L_eff = bfp_div(bfp_mul(bfp_mul(bfp_mul(r.R, kTsB), KB(0.5)), bfp_add(bfp(1), a_y)), bfp_sub(bfp(1), a_y));
      }
      progress("flux, friction, inertia: spinning (I/f, 1.4 A)");
      r.w_now_Q16 = 0;
      r.w_a = KB(kWaRadps);
      start_spin_window(a, r, r.w_a, Step::spin_a);
      return true;
    }
    case Step::spin_a:
    case Step::spin_b:
    case Step::spin_c:
    case Step::spin_h: {
      r.ws[0] = means(s);
      post(a, spin_cmd(r, bfp_div(bfp(r.w_now_Q16), kWQ16PerRadps), KB(kAccel0Radps2), 0U, periods(0.35)));
      r.step = static_cast<Step>(static_cast<int>(r.step) + 1);
      return true;
    }
    case Step::spin_a2:
    case Step::spin_b2:
    case Step::spin_c2:
    case Step::spin_h2: {
      r.ws[1] = means(s);
      Bfp par[2], perp[2];
      emf(r, r.ws[0], par[0], perp[0]);
      emf(r, r.ws[1], par[1], perp[1]);
      const Bfp w = r.ws[0].w;
      const Bfp p = bfp(r.p), I = KB(kISpinA);
      const Bfp k15pI = bfp_mul(bfp_mul(KB(1.5), p), I);
      if (r.step == Step::spin_a2) {
        r.epar_h[0] = par[0], r.epar_h[1] = par[1];  // kept for the rough friction
        r.phi_rough = bfp_div(bfp_mul(bfp_add(perp[0], perp[1]), KB(0.5)), w);
        r.w_b = bfp_mul(r.w_a, bfp(2));
        start_spin_window(a, r, r.w_b, Step::spin_b);
        return true;
      }
      if (r.step == Step::spin_b2) {
        const Bfp phi_b = bfp_div(bfp_mul(bfp_add(perp[0], perp[1]), KB(0.5)), w);
        // the rotor follows: the same flux at both speeds and a back-EMF well above noise
        const Bfp ratio = bfp_div(phi_b, r.phi_rough);
        if (bfp_sign(r.phi_rough) <= 0 || fx::bfp_lt(ratio, KB(0.8)) || fx::bfp_lt(KB(1.25), ratio) ||
            fx::bfp_lt(bfp_mul(phi_b, w), KB(0.01))) {
          fail(a, "flux: the rotor does not follow the rotating field (the motor does not turn)");
          return false;
        }
        r.phi_rough = phi_b;
        // v_q feedforward w (phi + L I) per frame step: the PI's ramp lag (and its q current) vanish
        {
          const Bfp Lm0 = bfp_mul(bfp_add(r.L_dq[0], r.L_dq[1]), KB(0.5));
          constexpr Bfp kRadpsPerStep = bfp_const(kTwoPi / 4294967296.0 / kTs);
          r.ff_q_pu = bfp_mul(bfp_mul(bfp_add(r.phi_rough, bfp_mul(Lm0, I)), kRadpsPerStep), kPuPerV);
        }
        // F ~ 1.5 p^2 I (E_par(wb) - E_par(wa)) / (wb^2 - wa^2)
        const Bfp dE = bfp_mul(bfp_sub(bfp_add(par[0], par[1]), bfp_add(r.epar_h[0], r.epar_h[1])), KB(0.5));
        const Bfp dw2 = bfp_sub(bfp_mul(r.w_b, r.w_b), bfp_mul(r.w_a, r.w_a));
        r.F_rough = bfp_div(bfp_mul(bfp_mul(k15pI, p), dE), dw2);
        // wc: friction torque 50 % of 1.5 p phi I; the ramps' top speed 1.2 wc within 85 % of the
        // voltage limit (|v| ~ R I + w (phi + L I)) and the board's speed limit (the overspeed
        // detector watches the spin as it watches RUN)
        const Bfp Lm = bfp_mul(bfp_add(r.L_dq[0], r.L_dq[1]), KB(0.5));
        const Bfp v_lim = bfp_mul(r.v_bus_V, KB(0.57 * 0.85));
        Bfp w_v = bfp_div(bfp_sub(v_lim, bfp_mul(r.R, I)), bfp_mul(bfp_add(r.phi_rough, bfp_mul(Lm, I)), KB(1.2)));
        constexpr double kSpinTopRadps = board::speed_max_rpm * kTwoPi / 60.0 / 1.2;
        if (fx::bfp_lt(KB(kSpinTopRadps), w_v)) w_v = KB(kSpinTopRadps);
        Bfp w_c = w_v;
        if (bfp_sign(r.F_rough) > 0) {
          const Bfp w_f = bfp_div(bfp_mul(bfp_mul(KB(0.5), bfp_mul(k15pI, r.phi_rough)), p), r.F_rough);
          if (fx::bfp_lt(w_f, w_c)) w_c = w_f;
        }
        if (fx::bfp_lt(w_c, r.w_a)) w_c = r.w_a;
        r.w_c = w_c;
        progress_vals("spin rough", "phi_Wb", r.phi_rough, "F_Nms", r.F_rough);
        start_spin_window(a, r, r.w_c, Step::spin_c);
        return true;
      }
      if (r.step == Step::spin_c2) {
        r.epar_c[0] = par[0], r.epar_c[1] = par[1];
        r.eperp_c[0] = perp[0], r.eperp_c[1] = perp[1];
        r.w_c_meas = w;
        r.w_h = bfp_mul(r.w_c, KB(0.5));
        start_spin_window(a, r, r.w_h, Step::spin_h);
        return true;
      }
      // spin_h2: F per half, phi per half (with F), the offset c0 of E_par
      r.w_h_meas = w;
      const Bfp dw2 = bfp_sub(bfp_mul(r.w_c_meas, r.w_c_meas), bfp_mul(w, w));
      Bfp F[2], phi[2];
      for (int h = 0; h < 2; ++h) {
        F[h] = bfp_div(bfp_mul(bfp_mul(k15pI, p), bfp_sub(r.epar_c[h], par[h])), dw2);
        const Bfp phi_cos = bfp_div(r.eperp_c[h], r.w_c_meas);
        const Bfp phi_sin = bfp_div(bfp_div(bfp_mul(F[h], r.w_c_meas), p), k15pI);
        phi[h] = fx::bfp_sqrt(bfp_add(bfp_mul(phi_cos, phi_cos), bfp_mul(phi_sin, phi_sin)));
      }
      r.res.F_Nms = bfp_mul(bfp_add(F[0], F[1]), KB(0.5));
      r.res.dF_Nms = bfp_mul(bfp_sub(F[0], F[1]), KB(0.5));
      r.res.phi_Wb = bfp_mul(bfp_add(phi[0], phi[1]), KB(0.5));
      r.res.dphi_Wb = bfp_mul(bfp_sub(phi[0], phi[1]), KB(0.5));
      const Bfp ratio = bfp_div(r.res.phi_Wb, r.phi_rough);
      if (fx::bfp_lt(ratio, KB(0.8)) || fx::bfp_lt(KB(1.25), ratio)) {
        fail(a, "flux: the rotor lost the rotating field at the higher speed (flux differs from the low-speed one)");
        return false;
      }
      if (bfp_sign(r.res.F_Nms) <= 0) {
        fail(a, "friction: E_par does not grow with speed (F <= 0)");
        return false;
      }
      progress_vals("spin", "phi_Wb", r.res.phi_Wb, "F_Nms", r.res.F_Nms);
      progress_vals("spin", "w_c_radps", r.w_c_meas, "w_h_radps", r.w_h_meas);
      r.epar_h[0] = par[0], r.epar_h[1] = par[1];
      // J ramps: wc/2 .. wc in 1 s, with a lead-in from w_lo = 0.2 wc (0.6 s of the same ramp)
      r.accel_J = bfp_mul(r.w_h, KB(1.0));
      r.accel_J_Q16 = to_wQ16(bfp_mul(r.accel_J, kTsB));
      if (r.accel_J_Q16 < 1) r.accel_J_Q16 = 1;
      r.w_lo = bfp_mul(r.w_c, KB(0.2));
      r.w_hi = bfp_mul(r.w_c, KB(1.2));
      progress("inertia: ramps");
      start_spin_window(a, r, r.w_lo, Step::j_lead);
      return true;
    }
    case Step::j_lead: {
      // up from w_lo to wc at accel_J, summed from wc/2
      const Bfp w_lo = bfp_div(bfp(r.w_now_Q16), kWQ16PerRadps);
      post(a, spin_cmd(r, r.w_c, r.accel_J, ramp_periods(bfp_sub(r.w_h, w_lo), r.accel_J_Q16), 0U));
      r.w_now_Q16 = to_wQ16(r.w_c);
      r.step = Step::j_up;
      return true;
    }
    case Step::j_up: {
      r.up = means(s);
      post(a, spin_cmd(r, r.w_hi, r.accel_J, 0U, 0U));
      r.w_now_Q16 = to_wQ16(r.w_hi);
      r.step = Step::j_over;
      return true;
    }
    case Step::j_over: {
      const Bfp w_hi = bfp_div(bfp(r.w_now_Q16), kWQ16PerRadps);
      post(a, spin_cmd(r, r.w_h, r.accel_J, ramp_periods(bfp_sub(w_hi, r.w_c), r.accel_J_Q16), 0U));
      r.w_now_Q16 = to_wQ16(r.w_h);
      r.step = Step::j_down;
      return true;
    }
    case Step::j_down: {
      r.down = means(s);
      // per ramp: mean E_par - c0 - F w^2 / (1.5 p^2 I) = +-J a_m mean(w) / (1.5 p I)
      const Bfp p = bfp(r.p), I = KB(kISpinA);
      const Bfp k15pI = bfp_mul(bfp_mul(KB(1.5), p), I);
      const Bfp k15p2I = bfp_mul(k15pI, p);
      const Bfp c0 = bfp_sub(bfp_mul(bfp_add(r.epar_h[0], r.epar_h[1]), KB(0.5)),
                             bfp_div(bfp_mul(r.res.F_Nms, bfp_mul(r.w_h_meas, r.w_h_meas)), k15p2I));
      const Bfp a_m = bfp_div(r.accel_J, p);
      // the rotor lags by a growing angle d along a ramp (the friction torque grows with speed):
      // its electrical speed is the frame's minus d' = +-F a_m / (1.5 p phi I cos d)
      const Bfp phi = r.res.phi_Wb;
      Bfp J[2];
      const Window* wins[2] = {&r.up, &r.down};
      for (int k = 0; k < 2; ++k) {
        Bfp par, perp;
        emf(r, *wins[k], par, perp);
        const Bfp e_par = bfp_sub(par, c0);
        const Bfp cos_d = bfp_div(perp, fx::bfp_sqrt(bfp_add(bfp_mul(e_par, e_par), bfp_mul(perp, perp))));
        Bfp d_rate = bfp_div(bfp_mul(r.res.F_Nms, a_m), bfp_mul(bfp_mul(k15pI, phi), cos_d));
        if (k == 1) d_rate = fx::bfp_neg(d_rate);
        const Bfp w_r = bfp_sub(wins[k]->w, d_rate);
        const Bfp w2_r = bfp_add(bfp_sub(wins[k]->w2, bfp_mul(bfp(2), bfp_mul(d_rate, wins[k]->w))), bfp_mul(d_rate, d_rate));
        const Bfp rest = bfp_sub(e_par, bfp_div(bfp_mul(r.res.F_Nms, w2_r), k15p2I));
        J[k] = bfp_div(bfp_mul(rest, k15pI), bfp_mul(a_m, w_r));
      }
      J[1] = fx::bfp_neg(J[1]);
      progress_vals("inertia", "J_up", J[0], "J_down", J[1]);
      r.res.J_kgm2 = bfp_mul(bfp_add(J[0], J[1]), KB(0.5));
      r.res.dJ_kgm2 = bfp_mul(bfp_sub(J[0], J[1]), KB(0.5));
      if (r.j_pass == 0) {
        // a light rotor needs a faster ramp for a signal above the inverter's errors: again with
        // J a_m = 15 % of the torque 1.5 p phi I (pass 1's J; if that is not positive, the fastest
        // ramp), the window no shorter than 50 ms plus 32 of the rotor's time constants J / F
        r.j_pass = 1;
        const Bfp J1 = bfp_sign(r.res.J_kgm2) > 0 ? r.res.J_kgm2 : Bfp{};
        const Bfp t_min = bfp_add(KB(0.05), bfp_div(bfp_mul(bfp(32), J1), r.res.F_Nms));
        Bfp a_e = bfp_div(bfp_sub(r.w_c, r.w_h), t_min);
        if (J1.m != 0) {
          const Bfp a_m2 = bfp_div(bfp_mul(KB(0.15), bfp_mul(bfp_mul(KB(1.5 * kISpinA), p), r.res.phi_Wb)), J1);
          if (fx::bfp_lt(bfp_mul(a_m2, p), a_e)) a_e = bfp_mul(a_m2, p);
        }
        if (fx::bfp_lt(bfp_mul(r.accel_J, KB(1.5)), a_e)) {
          r.accel_J = a_e;
          r.accel_J_Q16 = to_wQ16(bfp_mul(r.accel_J, kTsB));
          progress_vals("inertia: faster ramps", "accel_radps2", r.accel_J, "J_pass1", r.res.J_kgm2);
          start_spin_window(a, r, r.w_lo, Step::j_lead);
          return true;
        }
      }
      if (bfp_sign(r.res.J_kgm2) <= 0) {
        fail(a, "inertia: the ramps give J <= 0");
        return false;
      }
      if (fx::bfp_lt(bfp_mul(r.res.J_kgm2, KB(0.25)), fx::bfp_abs(r.res.dJ_kgm2))) {
        // the ramps up and down disagree by more than 25 % of J: a rotor too light for the ramps
        // the current loop can follow at this speed (its torque J a is lost in the friction's)
        fail(a, "inertia: the up and down ramps disagree by more than 25 % (rotor too light for the ramp method)");
        return false;
      }
      post(a, spin_cmd(r, Bfp{}, KB(kAccel0Radps2), 0U, 0U));
      r.w_now_Q16 = 0;
      r.step = Step::spin_stop;
      return true;
    }
    case Step::spin_stop: {
      exec_stop(a);
      r.res.valid = true;
      r.res.pole_pairs = r.p;
      g_result = r.res;
      const IdentResult& q = g_result;
      result_line("R_ohm", q.R_ohm, q.dR_ohm);
      result_line("v0_V", q.v0_V, Bfp{});
      result_line("Ld_H", q.Ld_H, q.dLd_H);
      result_line("Lq_H", q.Lq_H, q.dLq_H);
      result_line("phi_Wb", q.phi_Wb, q.dphi_Wb);
      result_line("J_kgm2", q.J_kgm2, q.dJ_kgm2);
      result_line("F_Nms", q.F_Nms, q.dF_Nms);
      Out().s("ok identify done pole_pairs ").i(q.pole_pairs).s(q.salient ? " salient (Ld and Lq differ by more than 5 %)" : " not salient").send();
      r.step = Step::idle;
      return true;
    }
    case Step::idle:
    case Step::done: break;
  }
  return true;
}

#undef KB

}  // namespace

IdentStart identify_start(App& a, int pole_pairs) {
  if (g_run.step != Step::idle || published_state(a) != DriveState::idle) return IdentStart::bad_state;
  if (pole_pairs < 1 || pole_pairs > 50) return IdentStart::bad_pole_pairs;
  g_run = Run{};
  g_run.p = pole_pairs;
  g_result = IdentResult{};
  g_run.step = Step::wait_state;
  a.drive.ident.req_start.store(true, std::memory_order_release);
  return IdentStart::ok;
}

void identify_result_units(std::int32_t out[13]) {
  const IdentResult& q = g_result;
  const Bfp v[13] = {q.R_ohm, fx::bfp_abs(q.dR_ohm), q.Ld_H, fx::bfp_abs(q.dLd_H), q.Lq_H, fx::bfp_abs(q.dLq_H), q.phi_Wb,
                     fx::bfp_abs(q.dphi_Wb), q.J_kgm2, fx::bfp_abs(q.dJ_kgm2), q.F_Nms, fx::bfp_abs(q.dF_Nms), q.v0_V};
  constexpr Bfp kUnit[13] = {bfp_const(1e6),  bfp_const(1e6),  bfp_const(1e9),  bfp_const(1e9),  bfp_const(1e9),
                             bfp_const(1e9),  bfp_const(1e9),  bfp_const(1e9),  bfp_const(1e12), bfp_const(1e12),
                             bfp_const(1e12), bfp_const(1e12), bfp_const(1e6)};
  for (int k = 0; k < 13; ++k) out[k] = fx::sat_q31(fx::bfp_to_fixed(bfp_mul(v[k], kUnit[k]), 0));
}

bool identify_running() { return g_run.step != Step::idle; }
const IdentResult& identify_result() { return g_result; }
int identify_step() { return static_cast<int>(g_run.step); }
int identify_steps() { return kStepsTotal; }

void identify_background(App& a) {
  Run& r = g_run;
  if (r.step == Step::idle) return;
  const DriveState st = published_state(a);
  if (r.step == Step::wait_state) {
    if (st == DriveState::offset_cal || st == DriveState::idle) return;  // (idle: the request not taken yet)
    if (st != DriveState::ident) return fail(a, "the drive did not enter the ident state");
    advance(a, r);
    return;
  }
  if (st != DriveState::ident) {
    const auto f = static_cast<FaultCode>(a.drive.shared.fault.load(std::memory_order_acquire));
    g_result = IdentResult{};
    r.step = Step::idle;
    Out().s("err identify: stopped (state ").s(drive::state_text(st)).s(f != FaultCode::none ? ", fault " : "")
        .s(f != FaultCode::none ? drive::fault_text(f) : "").s("; nothing written)").send();
    return;
  }
  if (!window_done(a)) return;
  advance(a, r);
}

}  // namespace hinf::app
