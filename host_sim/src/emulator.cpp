// Cycle-by-cycle emulator (see sim/emulator.h for the timing model).
#include "sim/emulator.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <sstream>

#include "hal_host/registers.h"

namespace hinf::sim {
namespace {

constexpr double kSqrt3 = 1.7320508075688772;
constexpr double kTwoPi = 6.283185307179586;
using cplx = std::complex<double>;

// phi1(x) = (e^x - 1)/x, accurate for all x (series near 0 avoids the cancellation).
inline double phi1(double x) {
  if (std::fabs(x) < 0.04) {  // truncation error < x^6/5040 < 1e-12
    return 1.0 + x * (0.5 + x * (1.0 / 6 + x * (1.0 / 24 + x * (1.0 / 120 + x * (1.0 / 720)))));
  }
  if (std::fabs(x) < 0.1) {
    return 1.0 + x * (0.5 + x * (1.0 / 6 + x * (1.0 / 24 + x * (1.0 / 120 + x * (1.0 / 720 + x / 5040)))));
  }
  return std::expm1(x) / x;
}
inline cplx phi1(cplx z) {
  if (std::abs(z) < 0.1) {
    return 1.0 + z * (0.5 + z * (1.0 / 6 + z * (1.0 / 24 + z * (1.0 / 120 + z * (1.0 / 720 + z / 5040.0)))));
  }
  return (std::exp(z) - 1.0) / z;
}
// Radians -> binary angle (one turn = 2^32), wrapping; the integer part of the turns is removed
// through int64 (exact for |theta| < 2^52 rad), no library call.
inline std::uint32_t angle_q32(double theta_rad) {
  const double turns = theta_rad * (1.0 / kTwoPi);
  const auto whole = static_cast<std::int64_t>(turns);
  double frac = turns - static_cast<double>(whole);
  if (frac < 0) frac += 1.0;
  return static_cast<std::uint32_t>(static_cast<std::uint64_t>(frac * 4294967296.0) & 0xFFFFFFFFULL);
}

// Phase currents from alpha-beta (amplitude-invariant, no zero sequence).
inline void abc(double ia, double ib, double out[3]) {
  out[0] = ia;
  out[1] = -0.5 * ia + 0.5 * kSqrt3 * ib;
  out[2] = -0.5 * ia - 0.5 * kSqrt3 * ib;
}
// Unit vectors of the three phase axes in the alpha-beta plane.
constexpr double kUx[3][2] = {{1.0, 0.0}, {-0.5, 0.5 * kSqrt3}, {-0.5, -0.5 * kSqrt3}};

}  // namespace

Emulator::Emulator(const EmulatorConfig& cfg) {
  const Board& b = cfg.board;
  const double f_pwm = cfg.f_pwm_Hz > 0 ? cfg.f_pwm_Hz : b.f_pwm_Hz;
  const double arr = b.f_timer_Hz / (2.0 * f_pwm);
  if (!(arr >= 16 && arr <= 65535 && std::fabs(arr - std::round(arr)) < 1e-9)) {
    throw SimError("f_timer / (2 f_pwm) must be an integer auto-reload value in 16..65535");
  }
  Timer& tm = timer_;
  tm.arr = static_cast<std::uint16_t>(std::lround(arr));
  tm.tick_s = 1.0 / b.f_timer_Hz;
  tm.Ts = 2.0 * tm.arr * tm.tick_s;
  tm.dt_ticks = cfg.dead_time_enabled ? std::round(b.dead_time_ticks()) : 0.0;
  tm.conv_ticks = std::round(b.conversion_delay_ticks());
  tm.update_at_peak = b.update_at_peak;
  tm.t_peak = tm.arr;
  tm.t_isr_ticks = tm.arr + tm.conv_ticks;
  tm.ref.fill(false);
  tm.pending_on.fill(-1.0);
  tm.ccr_active.fill(0.0);
  tm.ccr_first.fill(0.0);

  Plant& pl = plant_;
  pl.p0 = pl.p = cfg.motor;
  pl.mech = cfg.mech;
  pl.drive_omega_rad_s = cfg.drive_omega_rad_s;
  pl.x.theta_rad = cfg.theta0_rad;
  pl.x.omega_rad_s = cfg.mech == EmulatorConfig::Mech::driven ? cfg.drive_omega_rad_s
                     : cfg.mech == EmulatorConfig::Mech::locked ? 0.0
                                                                : cfg.omega0_rad_s;
  pl.x.v_bus_V = cfg.v_source_V;
  pl.ce = std::cos(theta_e_rad());
  pl.se = std::sin(theta_e_rad());

  bus_.model = cfg.bus;
  bus_.v_source_V = cfg.v_source_V;
  bus_.r_source_ohm = cfg.r_source_ohm;
  bus_.c_bus_F = cfg.c_bus_F;
  bus_.source_sinks = cfg.source_sinks;

  inv_.gate_cmd.fill(Gate::low);
  inv_.diode.fill(Diode::open);
  inv_.dead_zone_V = cfg.dead_zone_V;
  inv_.dead_zone_kind = cfg.dead_zone_kind;
  inv_.i_trip_A = cfg.i_trip_A == 0 ? b.i_trip_A : cfg.i_trip_A;

  Adc& ad = adc_;
  ad.rng.seed(cfg.seed);
  ad.fs = b.adc_full_scale();
  ad.vref_V = b.adc_vref_V;
  ad.counts_per_V = ad.fs / b.adc_vref_V;
  ad.amp_V_per_A = b.amp_gain * b.shunt_ohm;
  ad.amp_offset_V = b.amp_offset_V;
  ad.bus_divider = b.bus_divider;
  ad.shunt_ohm = b.shunt_ohm;
  ad.noise_A_rms = cfg.adc_noise_A_rms;
  ad.offset_A = cfg.adc_offset_A;
  ad.gain_error = cfg.adc_gain_error;
  ad.bus_noise_V_rms = cfg.adc_bus_noise_V_rms;
  hal::host::reset(tm.arr);
}

double Emulator::t_s() const { return (static_cast<double>(timer_.period) * 2.0 * timer_.arr + timer_.t_in_period) * timer_.tick_s; }

std::array<double, 3> Emulator::i_abc_A() const {
  double i[3];
  abc(plant_.x.i_alpha_A, plant_.x.i_beta_A, i);
  return {i[0], i[1], i[2]};
}
double Emulator::torque_Nm() const { return plant_.p.KT_NmPerA * (plant_.x.i_beta_A * plant_.ce - plant_.x.i_alpha_A * plant_.se); }
double Emulator::magnetic_energy_J() const {
  return 0.75 * plant_.p.L_H * (plant_.x.i_alpha_A * plant_.x.i_alpha_A + plant_.x.i_beta_A * plant_.x.i_beta_A);
}
double Emulator::kinetic_energy_J() const { return 0.5 * plant_.p.J_kgm2 * plant_.x.omega_rad_s * plant_.x.omega_rad_s; }

// ---------------------------------------------------------------------------------------------
// Exact step over h seconds with constant leg voltages v[3] (to the negative rail).
// Electrical: L dI/dt = V - R I - j w phi e^{j theta_e}, I = i_alpha + j i_beta, solved exactly
// for constant electrical speed w over the step (w from a predictor of the mechanical speed).
// Mechanical: J dw/dt = Te - F w - TL with Te averaged (trapezoid) over the step, exact in F.
[[gnu::always_inline]] inline void Emulator::step_exact(PlantState& x, double h, const double v[3], double tl) {
  // Plain real arithmetic with per-period coefficients (plant_.k): no division, no library call on the
  // usual path (std::complex multiplication and abs call library helpers: too slow here).
  const Plant::Coeffs& k = plant_.k;
  const double Va = (2.0 * v[0] - v[1] - v[2]) * (1.0 / 3.0);
  const double Vb = (v[1] - v[2]) * (1.0 / kSqrt3);
  const double i0r = x.i_alpha_A, i0i = x.i_beta_A;
  const double c0 = plant_.ce, s0 = plant_.se;
  const double w0 = x.omega_rad_s;
  const double te0 = k.KT * (i0i * c0 - i0r * s0);
  // Critical path of the whole emulator: w0 -> w_pred -> we -> z -> phi1(z) -> i1 -> te1 -> w1 ->
  // next step. Each shortening below gives the same bits as the plain formula (see the notes).
  double w_used = w0, we;
  const bool free = plant_.mech == EmulatorConfig::Mech::free;
  if (free) {
    const double w_pred = w0 + h * (te0 - k.F * w0 - tl) * k.inv_J;
    const double sum = w0 + w_pred;
    w_used = 0.5 * sum;
    we = k.half_pp * sum;  // = pp * (0.5 sum) bit for bit: the scaling by 1/2 is exact
  } else {
    we = k.pp * w_used;
  }
  const double ar = -k.a * h;
  const double phr = phi1(ar);
  const double ea = 1.0 + ar * phr;  // e^{-a h}
  // z = -(a + j we) h; phz = phi1(z); ez = e^z = 1 + z phz
  const double zr = ar, zi = -we * h;
  const double z2 = zr * zr + zi * zi;
  double pr, pi;
  if (z2 < 0.01) {
    // Horner on 1 + z/2 + z^2/6 + ...: to z^3/24 for |z| < 0.01 (error < |z|^4/120 < 1e-10),
    // to z^4/120 for |z| < 0.04 (error < 4e-11), else to z^6/5040 (error < 3e-8 at |z| = 0.1).
    // First step from (c, 0): (c zr - 0 zi + c', c zi + 0 zr) = (c zr + c', c zi) exactly, as
    // zr = -a h < 0 (h > 0, a > 0) makes 0 zr = -0, and x - (+-0) = x for x != 0, x + (-0) = x.
    static constexpr double kc[] = {1.0 / 5040, 1.0 / 720, 1.0 / 120, 1.0 / 24, 1.0 / 6, 0.5, 1.0};
    auto step = [&](double c) {
      const double nr = pr * zr - pi * zi + c, ni = pr * zi + pi * zr;
      pr = nr, pi = ni;
    };
    if (z2 < 1e-4) {
      pr = kc[3] * zr + kc[4];  // terms to z^3
      pi = kc[3] * zi;
    } else if (z2 < 1.6e-3) {
      pr = kc[2] * zr + kc[3];
      pi = kc[2] * zi;
      step(kc[4]);
    } else {
      pr = kc[0] * zr + kc[1];
      pi = kc[0] * zi;
      step(kc[2]);
      step(kc[3]);
      step(kc[4]);
    }
    step(kc[5]);
    step(kc[6]);
  } else {
    const cplx ph = phi1(cplx(zr, zi));
    pr = ph.real();
    pi = ph.imag();
  }
  // e^{j we h} by its series (|we h| < 0.04 in practice; error < x^6/720 + x^7/5040 < 6e-12),
  // exactly normalised by the re-anchoring on the angle every few periods
  double ejr, eji;
  const double xr = -zi;
  if (std::fabs(xr) < 0.04) {
    const double x2 = xr * xr;
    ejr = 1.0 - x2 * (0.5 - x2 * (1.0 / 24));
    eji = xr * (1.0 - x2 * (1.0 / 6 - x2 * (1.0 / 120)));
  } else {
    ejr = std::cos(xr);
    eji = std::sin(xr);
  }
  // EMF term: -(j we phi / L) * P0 * ejw * h * phz
  const double p1r = c0 * ejr - s0 * eji, p1i = c0 * eji + s0 * ejr;  // P1 = P0 ejw
  const double qr = p1r * pr - p1i * pi, qi = p1r * pi + p1i * pr;    // P1 phz
  const double k_emf = we * k.phi_over_L * h;
  const double kv = h * phr * k.inv_L;
  const double i1r = ea * i0r + kv * Va + k_emf * qi;
  const double i1i = ea * i0i + kv * Vb - k_emf * qr;
  const double te1 = k.KT * (i1i * p1r - i1r * p1i);
  double w1 = w0;
  if (free) {
    const double fr = -k.F_over_J * h;  // |fr| = F h / J < 0.01 for any PWM interval
    const double pf = std::fabs(fr) < 0.01 ? 1.0 + fr * (0.5 + fr * (1.0 / 6 + fr * (1.0 / 24))) : phi1(fr);
    // (0.5 (te0 + te1) - tl) g computed as (te0 + te1 - 2 tl) (g / 2): the same bits (halving and
    // doubling are exact), one multiplication less on the critical path
    w1 = (1.0 + fr * pf) * w0 + (te0 + te1 - 2.0 * tl) * (0.5 * (h * pf * k.inv_J));
  }
  // energy accounting: currents are close to linear in t over one step (h << L/R)
  const double i2 = (i0r * i0r + i0i * i0i + i0r * i1r + i0i * i1i + i1r * i1r + i1i * i1i) * (1.0 / 3.0);
  x.e_in_J += 0.75 * h * (Va * (i0r + i1r) + Vb * (i0i + i1i));
  x.e_cu_J += 1.5 * k.R * h * i2;
  if (bus_.model == BusModel::rc) {
    double i0a[3], i1a[3];
    abc(i0r, i0i, i0a);
    abc(i1r, i1i, i1a);
    double idc = 0;
    for (int k = 0; k < 3; ++k) {
      if (v[k] >= x.v_bus_V) idc += 0.5 * (i0a[k] + i1a[k]);  // leg on the positive rail
    }
    const double vs = bus_.v_source_V - bus_.r_source_ohm * idc;
    const double v_rc = vs + (x.v_bus_V - vs) * std::exp(-h / (bus_.r_source_ohm * bus_.c_bus_F));
    // a source that cannot sink: above it (its diode blocked) the capacitor alone takes the current
    x.v_bus_V = bus_.source_sinks || x.v_bus_V < bus_.v_source_V ? v_rc : x.v_bus_V - idc * h / bus_.c_bus_F;
  }
  x.i_alpha_A = i1r;
  x.i_beta_A = i1i;
  x.omega_rad_s = w1;
  x.theta_rad += w_used * h;
  plant_.ce = p1r;
  plant_.se = p1i;
}

// Leg voltages for the next interval. A switch that is on fixes its leg; with both switches
// off the conducting diode does; a leg with no diode conducting floats at the voltage that
// keeps its current at zero (limited to the rails; outside them a diode starts conducting).
void Emulator::leg_voltages(double v[3]) {
  const double vdc = plant_.x.v_bus_V;
  bool* open = inv_.open;
  inv_.n_open = 0;
  int& n_open = inv_.n_open;
  for (int k = 0; k < 3; ++k) {
    const Gate g = inv_.moe ? inv_.gate_cmd[k] : Gate::off;
    open[k] = false;
    if (k == fh_.open_leg) {  // disconnected phase: floats whatever the switches do
      inv_.diode[k] = Diode::open;
      open[k] = true;
      ++n_open;
      continue;
    }
    if (k == fh_.short_leg && (g == Gate::off || g == (fh_.short_plus ? Gate::high : Gate::low))) {
      v[k] = fh_.short_plus ? vdc : 0.0;  // held at the rail by the short (R_short << motor R)
      inv_.diode[k] = Diode::open;
      continue;
    }
    if (g == Gate::high) {
      v[k] = vdc;
    } else if (g == Gate::low) {
      v[k] = 0.0;
    } else if (inv_.diode[k] == Diode::low) {
      v[k] = 0.0;
    } else if (inv_.diode[k] == Diode::high) {
      v[k] = vdc;
    } else {
      open[k] = true;
      ++n_open;
    }
  }
  if (n_open == 0) return;
  const double we = plant_.p.pole_pairs * plant_.x.omega_rad_s;
  const double ea = -we * plant_.p.phi_Wb * plant_.se, eb = we * plant_.p.phi_Wb * plant_.ce;
  double e[3];
  abc(ea, eb, e);
  auto clamp_leg = [&](int k, double want) {
    if (k == fh_.open_leg) {  // a disconnected terminal is not clamped by the leg's diodes
      v[k] = want;
      return;
    }
    if (want < 0.0) {
      v[k] = 0.0;
      inv_.diode[k] = Diode::low;  // the current will rise through the low-side diode
    } else if (want > vdc) {
      v[k] = vdc;
      inv_.diode[k] = Diode::high;
    } else {
      v[k] = want;
    }
  };
  if (n_open == 1) {
    for (int k = 0; k < 3; ++k) {
      if (!open[k]) continue;
      const int y = (k + 1) % 3, zz = (k + 2) % 3;
      // i_k = 0 and di_k/dt = 0: v_k - v_n = e_k with v_n = (v_a + v_b + v_c)/3
      clamp_leg(k, 0.5 * (3.0 * e[k] + v[y] + v[zz]));
    }
    return;
  }
  // Two or three legs open: all currents are zero.
  plant_.x.i_alpha_A = 0.0;
  plant_.x.i_beta_A = 0.0;
  double vn;
  if (n_open == 2) {
    int z = 0;
    while (open[z]) ++z;
    vn = v[z] - e[z];
  } else {
    vn = 0.5 * (vdc - (std::max({e[0], e[1], e[2]}) + std::min({e[0], e[1], e[2]})));
  }
  for (int k = 0; k < 3; ++k) {
    if (open[k]) clamp_leg(k, vn + e[k]);
  }
}

// A floating leg's voltage is held over the interval while the EMF rotates: re-impose its
// zero current (one open leg: project onto i_k = 0; two or three: all currents are zero).
void Emulator::enforce_open_legs() {
  if (inv_.n_open == 0) return;
  int k = -1, n = 0;
  for (int j = 0; j < 3; ++j) {
    if (inv_.open[j] && inv_.diode[j] == Diode::open) {
      k = j;
      ++n;
    }
  }
  if (n >= 2) {
    plant_.x.i_alpha_A = 0.0;
    plant_.x.i_beta_A = 0.0;
  } else if (n == 1) {
    const double ik = plant_.x.i_alpha_A * kUx[k][0] + plant_.x.i_beta_A * kUx[k][1];
    plant_.x.i_alpha_A -= ik * kUx[k][0];
    plant_.x.i_beta_A -= ik * kUx[k][1];
  }
}

void Emulator::set_moe(bool on) {
  if (on == inv_.moe) return;
  inv_.moe = on;
  ir_.cur.gates_on = false;  // (inverter record: the interval saw both states)
  if (!on) {
    const auto i = i_abc_A();
    for (int k = 0; k < 3; ++k) inv_.diode[k] = i[k] > 1e-12 ? Diode::low : i[k] < -1e-12 ? Diode::high : Diode::open;
    if (fh_.open_leg >= 0) inv_.diode[fh_.open_leg] = Diode::open;
    note_gates_off();
  }
}

void Emulator::note_gates_off() {
  if (fh_.marked && fh_.t_off_mark < 0) fh_.t_off_mark = t_s();
}

// ---- fault injection ----
void Emulator::set_phase_short(int leg, bool rail_plus, double r_ohm) {
  fh_.short_leg = leg;
  fh_.short_plus = rail_plus;
  fh_.r_short = r_ohm;
  pred_.valid = false;
}
void Emulator::set_phase_phase_short(int leg, int leg2, double r_ohm) {
  fh_.pp_leg = leg;
  fh_.pp_leg2 = leg2;
  fh_.r_pp = r_ohm;
  pred_.valid = false;
}
void Emulator::set_encoder_fault(int mode, std::uint32_t offset_q32) {
  fh_.enc_mode = mode;
  fh_.enc_offset_q32 = offset_q32;
}
void Emulator::set_open_phase(int leg) {
  fh_.open_leg = leg;
  if (leg >= 0) {  // the current of the disconnected phase is forced to zero at once
    const double ik = plant_.x.i_alpha_A * kUx[leg][0] + plant_.x.i_beta_A * kUx[leg][1];
    plant_.x.i_alpha_A -= ik * kUx[leg][0];
    plant_.x.i_beta_A -= ik * kUx[leg][1];
    inv_.diode[leg] = Diode::open;
  }
  pred_.valid = false;
}
void Emulator::set_source_voltage(double v) {
  bus_.v_source_V = v;
  if (bus_.model == BusModel::ideal) plant_.x.v_bus_V = v;
}
void Emulator::set_locked(bool locked) {
  plant_.mech = locked ? EmulatorConfig::Mech::locked : EmulatorConfig::Mech::free;
  if (locked) plant_.x.omega_rad_s = 0.0;
}
void Emulator::set_adc_fault(int ch, int mode, int counts) {
  fh_.adc_mode[ch] = mode;
  fh_.adc_counts[ch] = counts;
}
void Emulator::mark(double watch_level_A) {
  fh_.marked = true;
  fh_.watch_A = watch_level_A;
  fh_.peak_mark = fh_.peak_sw_mark = 0;
  fh_.t_off_mark = fh_.t_cross_mark = -1;
  if (!inv_.moe) fh_.t_off_mark = t_s();  // already off at the injection
}

// Shoot-through through a shorted leg's opposite switch: current V_bus / R_short (an algebraic
// step: no inductance in the short's path), seen by the break comparator at once. Returns true
// if the break tripped.
bool Emulator::shoot_through_check() {
  if (!inv_.moe) return false;
  if (fh_.pp_leg >= 0) {
    // phase-to-phase short: the bus across it while the two legs sit on opposite rails
    const Gate g1 = inv_.gate_cmd[fh_.pp_leg], g2 = inv_.gate_cmd[fh_.pp_leg2];
    if ((g1 == Gate::high && g2 == Gate::low) || (g1 == Gate::low && g2 == Gate::high)) {
      const auto i = i_abc_A();
      const int hi = g1 == Gate::high ? fh_.pp_leg : fh_.pp_leg2;
      const double i_sw = std::fabs(plant_.x.v_bus_V / fh_.r_pp + i[static_cast<std::size_t>(hi)]);  // the high switch: short + its phase
      if (fh_.marked) {
        fh_.peak_sw_mark = std::max(fh_.peak_sw_mark, i_sw);
        if (fh_.watch_A > 0 && fh_.t_cross_mark < 0 && i_sw > fh_.watch_A) fh_.t_cross_mark = t_s();
      }
      if (inv_.i_trip_A > 0 && i_sw > inv_.i_trip_A) {
        apply_break();
        return true;
      }
    }
  }
  if (fh_.short_leg < 0) return false;
  const Gate opp = fh_.short_plus ? Gate::low : Gate::high;
  if (inv_.gate_cmd[fh_.short_leg] != opp) return false;
  const double i_x = i_abc_A()[static_cast<std::size_t>(fh_.short_leg)];
  const double i_s = plant_.x.v_bus_V / fh_.r_short;
  // low switch (short to +bus): carries i_s - i_x downwards; high switch (short to ground): i_x + i_s
  const double i_sw = std::fabs(fh_.short_plus ? i_s - i_x : i_x + i_s);
  if (fh_.marked) {
    fh_.peak_sw_mark = std::max(fh_.peak_sw_mark, i_sw);
    if (fh_.watch_A > 0 && fh_.t_cross_mark < 0 && i_sw > fh_.watch_A) fh_.t_cross_mark = t_s();
  }
  if (inv_.i_trip_A > 0 && i_sw > inv_.i_trip_A) {
    apply_break();
    return true;
  }
  return false;
}

// True if applying gate event `ev` at its time leaves the leg voltage unchanged, PROVABLY: the
// leg's current cannot have reached zero between the last integrated instant and ev.t (bound on
// |di/dt|), so the diode that conducts in the dead time is the one the present sign says. Then
// the interval need not be split there: integrating across the event is exact. (At each
// dead-time pair one of the two events is like that while |i| is not small.)
bool Emulator::gate_event_changes_nothing(const Ev& ev) {
  if (!inv_.moe) return true;  // switches off: gate commands do not reach the bridge
  if (fh_.legs()) return false;  // a shorted or open phase: always split (fault runs only)
  {
    // cheap early exit: the leg voltage changes (judged by the present current sign)
    const int kk = ev.leg;
    const Gate now = inv_.gate_cmd[kk];
    const double vdc0 = plant_.x.v_bus_V;
    double v_old;
    if (now == Gate::high || (now == Gate::off && inv_.diode[kk] == Diode::high)) {
      v_old = vdc0;
    } else if (now == Gate::low || (now == Gate::off && inv_.diode[kk] == Diode::low)) {
      v_old = 0.0;
    } else {
      return false;
    }
    const double ik = plant_.x.i_alpha_A * kUx[kk][0] + plant_.x.i_beta_A * kUx[kk][1];
    const double v_new = ev.gate == Gate::high ? vdc0 : ev.gate == Gate::low ? 0.0 : (ik > 0 ? 0.0 : vdc0);
    if (v_new != v_old) return false;
  }
  // Leg voltages of the pending interval [timer_.t_in_period, ev.t], dI/dt there and the curvature
  // bound: cached while the pending interval is not split (skipped events change no voltage).
  // d2I/dt2 = -(R/L) dI/dt - (1/L) dE/dt, |dE/dt| <= |we|^2 phi + |dw/dt| phi.
  if (!pred_.valid) {
    const double vdc = plant_.x.v_bus_V;
    double v[3];
    for (int j = 0; j < 3; ++j) {
      const Gate g = inv_.gate_cmd[j];
      if (g == Gate::high || (g == Gate::off && inv_.diode[j] == Diode::high)) {
        v[j] = vdc;
      } else if (g == Gate::low || (g == Gate::off && inv_.diode[j] == Diode::low)) {
        v[j] = 0.0;
      } else {
        return false;  // a floating leg: split
      }
    }
    const double va = (2.0 * v[0] - v[1] - v[2]) * (1.0 / 3.0), vb = (v[1] - v[2]) * (1.0 / kSqrt3);
    const double we = plant_.k.pp * plant_.x.omega_rad_s;
    const double ea = -we * plant_.p.phi_Wb * plant_.se, eb = we * plant_.p.phi_Wb * plant_.ce;
    const double da = (va - plant_.k.R * plant_.x.i_alpha_A - ea) * plant_.k.inv_L, db = (vb - plant_.k.R * plant_.x.i_beta_A - eb) * plant_.k.inv_L;
    pred_.da = da;
    pred_.db = db;
    pred_.curv = plant_.k.a * (std::fabs(da) + std::fabs(db)) + (we * we + 2e4) * plant_.p.phi_Wb * plant_.k.inv_L;  // |.|_1 >= |.|_2
    for (int j = 0; j < 3; ++j) pred_.v[j] = v[j];
    pred_.valid = true;
  }
  const int k = ev.leg;
  const double vdc = plant_.x.v_bus_V;
  const double da = pred_.da, db = pred_.db, curv = pred_.curv;
  const double dt = (ev.t - timer_.t_in_period) * timer_.tick_s;
  const double i0 = plant_.x.i_alpha_A * kUx[k][0] + plant_.x.i_beta_A * kUx[k][1];
  const double i1 = i0 + dt * (da * kUx[k][0] + db * kUx[k][1]);
  const double margin = curv * dt * dt + 1e-4;  // 2x the bound 1/2 curv dt^2, plus 0.1 mA
  if (!((i0 > margin && i1 > margin) || (i0 < -margin && i1 < -margin))) return false;
  const double v_old = pred_.v[k];
  const double v_new = ev.gate == Gate::high ? vdc : ev.gate == Gate::low ? 0.0 : (i1 > 0 ? 0.0 : vdc);
  return v_new == v_old;
}

void Emulator::on_gate(int k, Gate g) {
  inv_.gate_cmd[k] = g;
  if (!inv_.moe) return;  // switches off: the diode states are the bridge's own (set_moe, crossings)
  if (k == fh_.open_leg) return;  // disconnected: no current, no diode
  if (g == Gate::off) {
    // the leg's phase current (as abc(), up to the sign of a zero, which the thresholds ignore)
    const double i = plant_.x.i_alpha_A * kUx[k][0] + plant_.x.i_beta_A * kUx[k][1];
    inv_.diode[k] = i > 1e-12 ? Diode::low : i < -1e-12 ? Diode::high : Diode::open;
  } else {
    inv_.diode[k] = Diode::open;
  }
}

void Emulator::apply_break() {
  hal::host::Registers& r = hal::host::regs();
  r.moe = false;
  r.break_latched = true;
  note_gates_off();
  set_moe(false);
  if (inv_.break_events == 0) inv_.t_break = t_s();
  ++inv_.break_events;
}

void Emulator::trigger_break() { apply_break(); }

// Advance dt ticks with the present switch states, stopping inside the interval at a diode's
// current zero crossing or an overcurrent trip (located by linear interpolation of the current
// between the interval ends and re-stepped from the interval start).
void Emulator::advance(double dt) {
  pred_.valid = false;
  double rem = dt;
  // At most 16 located events (zero crossings, trip, ISR switching) per call; beyond that the
  // remaining time is integrated without event location (never left out).
  for (int iter = 0; rem > 1e-9; ++iter) {
    const bool locate = iter < 16;
    if (fh_.short_leg >= 0 || fh_.pp_leg >= 0) shoot_through_check();
    double v[3];
    leg_voltages(v);
    const double t0 = timer_.t_in_period;
    const PlantState x0 = plant_.x;
    const double ce0 = plant_.ce, se0 = plant_.se;
    step_exact(plant_.x, rem * timer_.tick_s, v, rec_.in.load_Nm);
    enforce_open_legs();
    double i0[3], i1[3];
    abc(plant_.x.i_alpha_A, plant_.x.i_beta_A, i1);
    bool have_i0 = false;
    auto need_i0 = [&]() {
      if (!have_i0) abc(x0.i_alpha_A, x0.i_beta_A, i0);
      have_i0 = true;
    };
    double f_best = 2.0;
    int what = -1;  // 0..2 diode crossing of that leg, 3 trip
    for (int k = 0; k < 3; ++k) {
      if (inv_.diode[k] == Diode::open) continue;
      const bool off = !inv_.moe || inv_.gate_cmd[k] == Gate::off;
      if (!off) continue;
      const double s = inv_.diode[k] == Diode::low ? 1.0 : -1.0;
      if (s * i1[k] < 0.0) {
        need_i0();
        const double f = (s * i0[k] <= 0.0) ? 0.0 : i0[k] / (i0[k] - i1[k]);
        if (f < f_best) {
          f_best = f;
          what = k;
        }
      }
    }
    if (inv_.moe && inv_.i_trip_A > 0) {
      for (int k = 0; k < 3; ++k) {
        const double a1 = std::fabs(i1[k]);
        if (a1 > inv_.i_trip_A) {
          need_i0();
          const double a0 = std::fabs(i0[k]);
          const double f = a0 >= inv_.i_trip_A ? 0.0 : (inv_.i_trip_A - a0) / (a1 - a0);
          if (f < f_best) {
            f_best = f;
            what = 3;
          }
        }
      }
    }
    if (!locate) what = -1;
    double h = rem;
    if (what >= 0) {
      plant_.x = x0;
      plant_.ce = ce0;
      plant_.se = se0;
      h = std::clamp(f_best, 0.0, 1.0) * rem;
      if (h > 0) step_exact(plant_.x, h * timer_.tick_s, v, rec_.in.load_Nm);
      enforce_open_legs();
    }
    // Observation points inside the committed step [t0, t0 + h] (not events: they do not split
    // the integration): the ADC sample at the counter peak and the end-of-conversion ISR.
    if (!adc_.sampled && timer_.t_peak > t0 - 1e-9 && timer_.t_peak <= t0 + h + 1e-9) {
      adc_sample_in_step(x0, ce0, se0, v, timer_.t_peak - t0, h);
      adc_.sampled = true;
      if (ir_.on && !timer_.update_at_peak) ir_.cur.i_mid_A = adc_.i_sample;  // valley mode: the peak is the middle
    }
    if (!adc_.isr_done && timer_.t_isr_ticks > t0 - 1e-9 && timer_.t_isr_ticks <= t0 + h + 1e-9) {
      adc_.isr_done = true;
      const double f = h > 0 ? (timer_.t_isr_ticks - t0) / h : 0.0;
      const bool moe_before = inv_.moe;
      call_isr(x0.theta_rad + f * (plant_.x.theta_rad - x0.theta_rad));
      if (hal::host::regs().moe != moe_before) {
        if (locate) {
          // the ISR switched the bridge at t_isr: the step ends there, the rest is re-detected
          plant_.x = x0;
          plant_.ce = ce0;
          plant_.se = se0;
          h = timer_.t_isr_ticks - t0;
          if (h > 0) step_exact(plant_.x, h * timer_.tick_s, v, rec_.in.load_Nm);
          enforce_open_legs();
        }
        what = -2;
      }
    }
    const double Va = (2.0 * v[0] - v[1] - v[2]) * (1.0 / 3.0), Vb = (v[1] - v[2]) * (1.0 / kSqrt3);
    rec_.v_int[0] += Va * h;
    rec_.v_int[1] += Vb * h;
    if (ir_.on) {
      // the leg voltages' integral of the inverter record, split at the update instant (peak mode)
      double h1 = h;
      if (timer_.update_at_peak && !ir_.started && timer_.t_peak <= t0 + h + 1e-9) {
        h1 = std::max(timer_.t_peak - t0, 0.0);
        for (int k = 0; k < 3; ++k) ir_.cur.v_leg_avg_V[k] += v[k] * h1;
        interval_boundary();
        h1 = h - h1;
      }
      for (int k = 0; k < 3; ++k) ir_.cur.v_leg_avg_V[k] += v[k] * h1;
    }
    rem -= h;
    timer_.t_in_period += h;
    double* ie = i1;
    if (what != -1) abc(plant_.x.i_alpha_A, plant_.x.i_beta_A, ie);
    for (int k = 0; k < 3; ++k) {
      const double a = std::fabs(ie[k]);
      if (a > rec_.peak_i) rec_.peak_i = a;
    }
    if (fh_.marked) {
      double a1 = 0;
      for (int k = 0; k < 3; ++k) a1 = std::max(a1, std::fabs(ie[k]));
      fh_.peak_mark = std::max(fh_.peak_mark, a1);
      if (fh_.watch_A > 0 && fh_.t_cross_mark < 0 && a1 > fh_.watch_A) {
        // crossing inside the step: linear between the step's end values
        double i0m[3];
        abc(x0.i_alpha_A, x0.i_beta_A, i0m);
        const double a0 = std::max({std::fabs(i0m[0]), std::fabs(i0m[1]), std::fabs(i0m[2])});
        const double f = a0 >= fh_.watch_A ? 0.0 : (fh_.watch_A - a0) / (a1 - a0);
        fh_.t_cross_mark = t_s() - (1.0 - f) * h * timer_.tick_s;
      }
    }
    if (what >= 0 && what < 3) {
      // conduction ends: project the current onto i_k = 0, the leg floats from here
      const double ik = ie[what];
      plant_.x.i_alpha_A -= ik * kUx[what][0];
      plant_.x.i_beta_A -= ik * kUx[what][1];
      inv_.diode[what] = Diode::open;
    } else if (what == 3) {
      apply_break();
    } else if (what == -2) {
      set_moe(hal::host::regs().moe);
    }
  }
}

// Compare preload transfer, evaluated at the valley (the ISR cannot run between the valley and the
// peak, so the preload seen here is the one transferred at the coming peak): valley mode (RCR = 0)
// uses it for the whole period; peak mode (RCR = 1) keeps the previous value for the up-count
// half and uses the new one from the peak on. Then the input dead zone / backlash on the
// differential (phase) part of the pole voltages.
void Emulator::update_event() {
  const hal::host::Registers& r = hal::host::regs();
  timer_.ccr_first = timer_.ccr_active;
  const double c[3] = {static_cast<double>(r.ccr_preload.a), static_cast<double>(r.ccr_preload.b),
                       static_cast<double>(r.ccr_preload.c)};
  for (int k = 0; k < 3; ++k) timer_.ccr_active[k] = std::clamp(c[k], 0.0, static_cast<double>(timer_.arr));
  if (inv_.dead_zone_V > 0) {
    const double vdc = plant_.x.v_bus_V;
    double u[3];
    for (int k = 0; k < 3; ++k) u[k] = (timer_.ccr_active[k] / timer_.arr - 0.5) * vdc;
    const double u0 = (u[0] + u[1] + u[2]) / 3.0;
    for (int k = 0; k < 3; ++k) {
      const double xin = u[k] - u0;
      double y;
      if (inv_.dead_zone_kind == DeadZoneKind::dead_zone) {
        y = xin > inv_.dead_zone_V ? xin - inv_.dead_zone_V : xin < -inv_.dead_zone_V ? xin + inv_.dead_zone_V : 0.0;
      } else {
        y = inv_.dz_state[k];
        if (xin > y + inv_.dead_zone_V) y = xin - inv_.dead_zone_V;
        if (xin < y - inv_.dead_zone_V) y = xin + inv_.dead_zone_V;
        inv_.dz_state[k] = y;
      }
      timer_.ccr_active[k] = std::clamp(((y + u0) / vdc + 0.5) * timer_.arr, 0.0, static_cast<double>(timer_.arr));
    }
  }
  if (!timer_.update_at_peak) timer_.ccr_first = timer_.ccr_active;
}

void Emulator::Timer::build_events() {
  const double A = arr, P = 2.0 * arr;
  // Each leg's events come out in time order (non-decreasing); the three lists are merged by time,
  // ties to the lower leg: the order of a stable sort of the legs' events pushed leg by leg.
  Ev per[3][9];  // at most 8 events per leg and period, plus the sentinel
  int cnt[3];
  for (int k = 0; k < 3; ++k) {
    Ev* out = per[k];
    int n = 0;
    // PWM mode 1: the reference is high while the counter is below the compare value; c1 acts
    // while counting up (valley -> peak), c2 while counting down (equal in valley mode).
    const double c1 = ccr_first[k], c2 = ccr_active[k];
    bool lvl = ref[k];
    double pend = pending_on[k];
    double et[4];
    bool el[4];
    int ne = 0;
    const bool start = c1 > 0;
    if (start != lvl) {
      et[ne] = 0;
      el[ne++] = start;
    }
    if (c1 > 0 && c1 < A) {
      et[ne] = c1;
      el[ne++] = false;
    }
    const bool up_end = c1 >= A, down_start = c2 >= A;  // level just before / after the peak
    if (up_end != down_start) {
      et[ne] = A;
      el[ne++] = down_start;
    }
    if (c2 > 0 && c2 < A) {
      et[ne] = P - c2;
      el[ne++] = true;
    }
    const auto kk = static_cast<std::int8_t>(k);
    for (int e = 0; e < ne; ++e) {
      if (pend >= 0 && pend < et[e]) out[n++] = Ev{pend, kk, lvl ? Gate::high : Gate::low};
      out[n++] = Ev{et[e], kk, Gate::off};
      lvl = el[e];
      pend = et[e] + dt_ticks;
    }
    if (pend >= 0) {
      if (pend < P) {
        out[n++] = Ev{pend, kk, lvl ? Gate::high : Gate::low};
        pend = -1;
      } else {
        pend -= P;
      }
    }
    ref[k] = lvl;
    pending_on[k] = pend;
    cnt[k] = n;
  }
  // merge behind a sentinel per leg (t = +inf): the smallest head time, on equal times the lower leg
  n_ev = cnt[0] + cnt[1] + cnt[2];
  for (int k = 0; k < 3; ++k) per[k][cnt[k]].t = HUGE_VAL;
  const Ev *h0 = per[0], *h1 = per[1], *h2 = per[2];
  for (int e = 0; e < n_ev; ++e) {
    const double a = h0->t, b = h1->t, c = h2->t;
    if (a <= b && a <= c) {
      ev[e] = *h0++;
    } else if (b <= c) {
      ev[e] = *h1++;
    } else {
      ev[e] = *h2++;
    }
  }
}

std::uint16_t Emulator::Adc::quantise(double v_adc) const {
  // round half up of the clamped count c = v / vref * fs (no library call: baseline x86-64 has no
  // roundsd). Fast path without the division: v * (fs / vref) differs from c by a few ulp
  // (< 1e-11 counts), so its rounded count is c's unless it lies within 1e-7 of a rounding
  // boundary (k + 1/2); there the exact expression decides. Same counts, bit for bit.
  const double cf = std::clamp(v_adc * counts_per_V, 0.0, fs) + 0.5;
  const auto n = static_cast<std::uint16_t>(cf);
  const double frac = cf - static_cast<double>(n);
  if (frac > 1e-7 && frac < 1.0 - 1e-7) return n;
  const double c = std::clamp(v_adc / vref_V * fs, 0.0, fs);
  return static_cast<std::uint16_t>(c + 0.5);
}

// The ADC sample at the counter peak, inside a step of h ticks from state x0 (voltages v):
// cubic Hermite interpolation of the current between the step's ends with the exact end
// derivatives dI/dt = (V - R I - E)/L (error ~ (R h / L)^4 / 384 of the ripple: < 1e-7 A).
void Emulator::adc_sample_in_step(const PlantState& x0, double ce0, double se0, const double v[3], double tau, double h) {
  const double Va = (2.0 * v[0] - v[1] - v[2]) * (1.0 / 3.0), Vb = (v[1] - v[2]) * (1.0 / kSqrt3);
  const double phi = plant_.p.phi_Wb;
  const double we0 = plant_.k.pp * x0.omega_rad_s, we1 = plant_.k.pp * plant_.x.omega_rad_s;
  const double d0a = (Va - plant_.k.R * x0.i_alpha_A + we0 * phi * se0) * plant_.k.inv_L;
  const double d0b = (Vb - plant_.k.R * x0.i_beta_A - we0 * phi * ce0) * plant_.k.inv_L;
  const double d1a = (Va - plant_.k.R * plant_.x.i_alpha_A + we1 * phi * plant_.se) * plant_.k.inv_L;
  const double d1b = (Vb - plant_.k.R * plant_.x.i_beta_A - we1 * phi * plant_.ce) * plant_.k.inv_L;
  double ia = x0.i_alpha_A, ib = x0.i_beta_A, c = ce0, sn = se0;
  if (h > 0) {
    const double sr = tau / h, hs = h * timer_.tick_s;
    const double s2 = sr * sr, s3 = s2 * sr;
    const double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + sr, h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
    ia = h00 * x0.i_alpha_A + h10 * hs * d0a + h01 * plant_.x.i_alpha_A + h11 * hs * d1a;
    ib = h00 * x0.i_beta_A + h10 * hs * d0b + h01 * plant_.x.i_beta_A + h11 * hs * d1b;
    // angle at the sample for the rotor-frame perturbation: linear between the phasors
    // (error ~ (we h)^2 / 8 < 2e-4 rad, irrelevant for a sensor perturbation)
    c = ce0 + sr * (plant_.ce - ce0);
    sn = se0 + sr * (plant_.se - se0);
  }
  double i[3];
  abc(ia, ib, i);
  // measurement perturbation given in the true rotor frame
  const double wa = rec_.in.w_d_A * c - rec_.in.w_q_A * sn, wb = rec_.in.w_d_A * sn + rec_.in.w_q_A * c;
  double w[3];
  abc(wa, wb, w);
  for (int k = 0; k < 3; ++k) {
    adc_.i_sample[static_cast<std::size_t>(k)] = i[k];
    const Gate g = inv_.moe ? inv_.gate_cmd[k] : Gate::off;
    // low-side shunt: carries the phase current only while the low switch or diode conducts
    const bool shunt = g == Gate::low || (g == Gate::off && inv_.diode[k] == Diode::low);
    double ik = shunt ? i[k] : 0.0;
    // a leg shorted to +bus: its low switch carries the shoot-through V_bus / R_short through the shunt
    if (k == fh_.short_leg && fh_.short_plus && g == Gate::low) ik -= x0.v_bus_V / fh_.r_short;
    // a leg shorted to ground: the short in parallel with the shunt path takes its share of the
    // phase current (current divider, the low switch's resistance neglected against the shunt)
    if (k == fh_.short_leg && !fh_.short_plus && shunt) ik *= fh_.r_short / (fh_.r_short + adc_.shunt_ohm);
    double im = ik * (1.0 + adc_.gain_error) + w[k] + adc_.offset_A;
    if (adc_.noise_A_rms > 0) im += adc_.noise_A_rms * adc_.next_gauss();
    adc_.jdr_pending[static_cast<std::size_t>(k)] = adc_.quantise(adc_.amp_offset_V + adc_.amp_V_per_A * im);  // gain * shunt * im
  }
  const double v_bus_meas = adc_.bus_noise_V_rms > 0 ? x0.v_bus_V + adc_.bus_noise_V_rms * adc_.next_gauss() : x0.v_bus_V;
  adc_.jdr_pending[3] = adc_.quantise(v_bus_meas * adc_.bus_divider);
  for (int ch = 0; ch < 4; ++ch) {  // injected ADC faults
    if (fh_.adc_mode[ch] == 1) {
      adc_.jdr_pending[ch] = static_cast<std::uint16_t>(fh_.adc_counts[ch]);
    } else if (fh_.adc_mode[ch] == 2) {
      const int c = std::clamp(static_cast<int>(adc_.jdr_pending[ch]) + fh_.adc_counts[ch], 0, static_cast<int>(adc_.fs));
      adc_.jdr_pending[ch] = static_cast<std::uint16_t>(c);
    }
  }
  adc_.t_sample = (static_cast<double>(timer_.period) * 2.0 * timer_.arr + timer_.t_peak) * timer_.tick_s;
}

// End of conversion at t_isr (mechanical angle theta_m there): JDR, time base and encoder
// refreshed, the firmware ISR called.
void Emulator::call_isr(double theta_m) {
  hal::host::Registers& r = hal::host::regs();
  r.jdr = hal::AdcInjected{adc_.jdr_pending[0], adc_.jdr_pending[1], adc_.jdr_pending[2], adc_.jdr_pending[3]};
  const double t = (static_cast<double>(timer_.period) * 2.0 * timer_.arr + timer_.t_isr_ticks) * timer_.tick_s;
  adc_.t_isr = t;
  r.now_us = static_cast<std::uint32_t>(static_cast<std::uint64_t>(t * 1e6) & 0xFFFFFFFFULL);
  r.encoder_q32 = angle_q32(theta_m * plant_.p.pole_pairs);
  if (fh_.enc_mode == 1) {
    r.encoder_q32 = fh_.enc_frozen_q32;
  } else {
    fh_.enc_frozen_q32 = r.encoder_q32;
    if (fh_.enc_mode == 2) r.encoder_q32 += fh_.enc_offset_q32;
  }
  adc_.theta_isr_q32 = r.encoder_q32;
  if (isr) isr();
}

// Standard normal deviates of the ADC noise, drawn from the generator in batches: the same
// sequence as one draw per use (nothing else draws from rng), and the batch's independent draws
// overlap in the CPU (each needs a log, a division and a square root).
double Emulator::Adc::next_gauss() {
  if (gauss_pos == kGaussBatch) {
    for (double& g : gauss_buf) g = gauss(rng);
    gauss_pos = 0;
  }
  return gauss_buf[gauss_pos++];
}

std::uint32_t Emulator::theta_e_q32() const { return angle_q32(theta_e_rad()); }

void Emulator::check_finite() const {
  const PlantState& x = plant_.x;
  if (std::isfinite(x.i_alpha_A) && std::isfinite(x.i_beta_A) && std::isfinite(x.omega_rad_s) &&
      std::isfinite(x.theta_rad) && std::isfinite(x.v_bus_V)) {
    return;
  }
  std::ostringstream os;
  os.precision(9);
  os << "plant state became non-finite at t = " << t_s() << " s (period " << timer_.period << "): i_alpha_A = " << x.i_alpha_A
     << ", i_beta_A = " << x.i_beta_A << ", omega_rad_s = " << x.omega_rad_s << ", theta_rad = " << x.theta_rad
     << ", v_bus_V = " << x.v_bus_V << ", load_Nm = " << rec_.in.load_Nm;
  throw SimError(os.str());
}

// Motor parameters and the integrator's coefficients for new parameter scales.
void Emulator::Plant::rescale(const PeriodInputs& in, double t0) {
  p = p0;
  p.R_ohm *= in.R_scale;
  p.L_H *= in.L_scale;
  p.F_Nms *= in.F_scale;
  if (!(p.R_ohm > 0 && p.L_H > 0 && p.F_Nms >= 0)) {
    std::ostringstream os;
    os << "non-physical motor parameters at t = " << t0 << " s: R_ohm = " << p.R_ohm << ", L_H = " << p.L_H
       << ", F_Nms = " << p.F_Nms;
    throw SimError(os.str());
  }
  k.R = p.R_ohm;
  k.a = p.R_ohm / p.L_H;
  k.inv_L = 1.0 / p.L_H;
  k.phi_over_L = p.phi_Wb / p.L_H;
  k.inv_J = 1.0 / p.J_kgm2;
  k.F = p.F_Nms;
  k.F_over_J = p.F_Nms / p.J_kgm2;
  k.KT = p.KT_NmPerA;
  k.pp = p.pole_pairs;
  k.half_pp = 0.5 * p.pole_pairs;
  scales[0] = in.R_scale;
  scales[1] = in.L_scale;
  scales[2] = in.F_scale;
}

// The inverter record's interval boundary (the update instant): the interval in progress is
// complete (its integral becomes the average), the next one starts with this period's compare.
void Emulator::interval_boundary() {
  const double P = 2.0 * timer_.arr;
  const double t_now = static_cast<double>(timer_.period) * P + (timer_.update_at_peak ? timer_.t_peak : 0.0);
  if (ir_.open) {
    for (int k = 0; k < 3; ++k) ir_.cur.v_leg_avg_V[k] /= P;
    ir_.done = ir_.cur;
    ++ir_.n_done;
  }
  ir_.started = ir_.open = true;
  ir_.cur = ActionInterval{};
  ir_.cur.t_start_s = t_now * timer_.tick_s;
  ir_.cur.gates_on = inv_.moe;
  ir_.cur.v_bus_V = plant_.x.v_bus_V;
  ir_.cur.compare = timer_.ccr_active;
  ir_.cur.i_off_high_A = ir_.next_off_high;
  ir_.cur.i_off_low_A = ir_.next_off_low;
  ir_.cur.i_mid_A.fill(NAN);
  ir_.next_off_high.fill(NAN);
  ir_.next_off_low.fill(NAN);
}

// The inverter record's edge currents: before gate event ev is applied, the current of its leg at
// ev.t (the plant is there, or the event changes nothing and the current is extrapolated along the
// pending interval's derivative, as gate_event_changes_nothing judged it).
void Emulator::interval_edge(const Ev& ev) {
  if (ev.gate != Gate::off) return;
  if (!inv_.moe) ir_.cur.gates_on = false;
  const int k = ev.leg;
  double i = plant_.x.i_alpha_A * kUx[k][0] + plant_.x.i_beta_A * kUx[k][1];
  if (pred_.valid) i += (ev.t - timer_.t_in_period) * timer_.tick_s * (pred_.da * kUx[k][0] + pred_.db * kUx[k][1]);
  const Gate before = inv_.gate_cmd[k];
  const bool next = timer_.update_at_peak && !ir_.started && ev.t >= timer_.t_peak;
  if (before == Gate::high) (next ? ir_.next_off_high : ir_.cur.i_off_high_A)[k] = i;
  if (before == Gate::low) (next ? ir_.next_off_low : ir_.cur.i_off_low_A)[k] = i;
}

void Emulator::step_period() {
  const double t0 = t_s();
  if (inputs) rec_.in = inputs(t0);
  plant_.apply_scales(rec_.in, t0);
  hal::host::Registers& r = hal::host::regs();
  // emulated IWDG: expired since its last kick -> outputs off (the MCU would reset)
  if (r.wdg_running && !r.wdg_expired && r.now_us - r.wdg_last_kick_us > r.wdg_timeout_us) {
    r.wdg_expired = true;
    r.moe = false;
    wdg_.t_expired_s = t0;
  }
  set_moe(r.moe);
  if (plant_.mech == EmulatorConfig::Mech::driven) plant_.x.omega_rad_s = plant_.drive_omega_rad_s;
  update_event();
  if (ir_.on) {
    ir_.started = false;  // (peak mode: the update instant of this period is still ahead)
    if (timer_.update_at_peak) {
      ir_.cur.i_mid_A = i_abc_A();  // the valley: the middle of the interval begun at the last peak
    } else {
      interval_boundary();
    }
  }
  timer_.build_events();
  timer_.t_in_period = 0;
  adc_.sampled = false;
  adc_.isr_done = false;
  const double w_start = plant_.x.omega_rad_s;
  rec_.v_int[0] = rec_.v_int[1] = 0;
  const double P = 2.0 * timer_.arr;
  timer_.ev[timer_.n_ev] = Ev{P, -1, Gate::off};  // sentinel: the period's end
  for (int e = 0;; ++e) {
    const Ev& ev = timer_.ev[e];
    if (ev.leg >= 0 && gate_event_changes_nothing(ev)) {
      // same leg voltage before and after: apply it without splitting the interval
      if (ir_.on) interval_edge(ev);
      on_gate(ev.leg, ev.gate);
      continue;
    }
    if (ev.t > timer_.t_in_period) advance(ev.t - timer_.t_in_period);
    if (ev.leg < 0) break;
    timer_.t_in_period = ev.t;
    pred_.valid = false;
    if (ir_.on) interval_edge(ev);
    on_gate(ev.leg, ev.gate);
  }
  {
    // friction and load work over the period (trapezoid in the speed, which changes by < 1e-3
    // relative per period; the electrical terms are integrated per interval in step_exact)
    const double w1 = plant_.x.omega_rad_s;
    plant_.x.e_fric_J += plant_.k.F * timer_.Ts * (w_start * w_start + w_start * w1 + w1 * w1) * (1.0 / 3.0);
    plant_.x.e_load_J += rec_.in.load_Nm * timer_.Ts * 0.5 * (w_start + w1);
  }
  rec_.v_avg[0] = rec_.v_int[0] / P;
  rec_.v_avg[1] = rec_.v_int[1] / P;
  ++timer_.period;
  timer_.t_in_period = 0;
  // re-anchor the rotating phasor on the angle every 8 periods (no drift; the series rotation
  // in between is accurate to 1e-11 per step)
  if ((timer_.period & 7U) == 0) {
    plant_.ce = std::cos(theta_e_rad());
    plant_.se = std::sin(theta_e_rad());
  }
  check_finite();
}

void Emulator::run_for(double seconds) {
  const auto n = static_cast<std::uint64_t>(std::llround(seconds / timer_.Ts));
  for (std::uint64_t k = 0; k < n; ++k) step_period();
}

}  // namespace hinf::sim
