// Double-precision reference of the robust law family (see ref_law.h).
#include "ref_law.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace hinf::ref {

// ---- table ---------------------------------------------------------------------------------

void Table::load(const std::string& csv_path) {
  path_ = csv_path;
  std::ifstream f(csv_path);
  if (!f) throw std::runtime_error(csv_path + ": cannot open the gain table CSV");
  std::string line;
  if (!std::getline(f, line)) throw std::runtime_error(csv_path + ":1: empty file");
  {
    std::stringstream s(line);
    std::string c;
    std::getline(s, c, ',');  // grid column
    while (std::getline(s, c, ',')) {
      col_[c] = static_cast<int>(names_.size());
      names_.push_back(c);
    }
  }
  int ln = 1;
  while (std::getline(f, line)) {
    ++ln;
    if (line.empty()) continue;
    std::stringstream s(line);
    std::string c;
    std::vector<double> row;
    std::getline(s, c, ',');
    char* end = nullptr;
    const double x = std::strtod(c.c_str(), &end);
    if (end == c.c_str()) throw std::runtime_error(csv_path + ":" + std::to_string(ln) + ": bad grid value '" + c + "'");
    while (std::getline(s, c, ',')) {
      const double v = std::strtod(c.c_str(), &end);
      if (end == c.c_str()) throw std::runtime_error(csv_path + ":" + std::to_string(ln) + ": bad number '" + c + "'");
      row.push_back(v);
    }
    if (row.size() != names_.size())
      throw std::runtime_error(csv_path + ":" + std::to_string(ln) + ": " + std::to_string(row.size()) + " values, header has " +
                               std::to_string(names_.size()));
    if (!grid_.empty() && !(x > grid_.back())) throw std::runtime_error(csv_path + ":" + std::to_string(ln) + ": grid not increasing");
    grid_.push_back(x);
    rows_.push_back(row);
  }
  if (grid_.size() < 2) throw std::runtime_error(csv_path + ": fewer than two grid points");
}

int Table::col(const std::string& name) const {
  const auto it = col_.find(name);
  if (it == col_.end()) throw std::runtime_error(path_ + ": no column '" + name + "'");
  return it->second;
}

void Table::interp(double x, std::vector<double>& out) const {
  out.resize(names_.size());
  if (x <= grid_.front()) { out = rows_.front(); return; }
  if (x >= grid_.back()) { out = rows_.back(); return; }
  const auto it = std::upper_bound(grid_.begin(), grid_.end(), x);
  const std::size_t k = static_cast<std::size_t>(it - grid_.begin()) - 1U;
  const double t = (x - grid_[k]) / (grid_[k + 1] - grid_[k]);
  for (std::size_t e = 0; e < names_.size(); ++e) out[e] = rows_[k][e] + t * (rows_[k + 1][e] - rows_[k][e]);
}

// ---- options -------------------------------------------------------------------------------

// The options of today's `robust` law (its table robust_gains.csv): no estimators, no limit.
Options today_options() {
  Options o;
  o.R_d = -1;
  o.r_est = 0;
  o.i_lim_A = 0;
  o.governor = 0;
  o.gov_u3 = 0;
  o.l_est = 0;
  o.l_reg = 0;
  o.l_track = 1;
  o.start_id_s = 0;
  o.id_shadow = 0;
  o.l_margin = 1.0;
  o.r_inj_A = 0;
  o.r_margin = 0;
  o.w_est = 0;
  return o;
}

Options parse_options(const char* text) {
  Options o;
  if (text == nullptr) return o;
  std::stringstream s(text);
  std::string kv;
  while (std::getline(s, kv, ',')) {
    if (kv.empty()) continue;
    const auto eq = kv.find('=');
    if (eq == std::string::npos) throw std::runtime_error("HINF_REF_OPTS: '" + kv + "' is not key=value");
    const std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
    if (k == "preset") {  // preset=today: today's law; must come first (later keys override it)
      if (v != "today") throw std::runtime_error("HINF_REF_OPTS: preset '" + v + "' unknown (available: today)");
      o = today_options();
      continue;
    }
    char* end = nullptr;
    const double x = std::strtod(v.c_str(), &end);
    if (end == v.c_str() || *end != '\0') throw std::runtime_error("HINF_REF_OPTS: key '" + k + "': bad number '" + v + "'");
    if (k == "R_d") o.R_d = x;
    else if (k == "L_d") o.L_d = x;
    else if (k == "r_est") o.r_est = static_cast<int>(x);
    else if (k == "r_tau_s") o.r_tau_s = x;
    else if (k == "r_filt_s") o.r_filt_s = x;
    else if (k == "r_w_min") o.r_w_min = x;
    else if (k == "r_lambda") o.r_lambda = x;
    else if (k == "r_speed") o.r_speed = static_cast<int>(x);
    else if (k == "r_margin") o.r_margin = x;
    else if (k == "r_inj_A") o.r_inj_A = x;
    else if (k == "r_inj_hz") o.r_inj_hz = x;
    else if (k == "r_min") o.r_min = x;
    else if (k == "r_max") o.r_max = x;
    else if (k == "i_lim_A") o.i_lim_A = x;
    else if (k == "governor") o.governor = static_cast<int>(x);
    else if (k == "gov_tau_s") o.gov_tau_s = x;
    else if (k == "gov_acc") o.gov_acc = x;
    else if (k == "gov_u3") o.gov_u3 = x;
    else if (k == "l_est") o.l_est = static_cast<int>(x);
    else if (k == "l_tau_s") o.l_tau_s = x;
    else if (k == "l_eps") o.l_eps = x;
    else if (k == "l_min") o.l_min = x;
    else if (k == "l_init") o.l_init = x;
    else if (k == "r_init") o.r_init = x;
    else if (k == "start_id_s") o.start_id_s = x;
    else if (k == "l_track") o.l_track = static_cast<int>(x);
    else if (k == "id_s") o.id_s = x;
    else if (k == "id_gain") o.id_gain = x;
    else if (k == "l_start_s") o.l_start_s = x;
    else if (k == "l_tau_start_s") o.l_tau_start_s = x;
    else if (k == "l_reg") o.l_reg = static_cast<int>(x);
    else if (k == "l_dither_A") o.l_dither_A = x;
    else if (k == "l_margin") o.l_margin = x;
    else if (k == "l_max") o.l_max = x;
    else if (k == "verbose") o.verbose = static_cast<int>(x);
    else if (k == "w_est") o.w_est = static_cast<int>(x);
    else if (k == "id_shadow") o.id_shadow = static_cast<int>(x);
    else if (k == "w_gain") o.w_gain = x;
    else if (k == "w_band_A") o.w_band_A = x;
    else if (k == "w_emax_A") o.w_emax_A = x;
    else if (k == "w_max_A") o.w_max_A = x;
    else if (k == "w_slope") o.w_slope = static_cast<int>(x);
    else throw std::runtime_error("HINF_REF_OPTS: unknown key '" + k + "'");
  }
  return o;
}

// ---- law -----------------------------------------------------------------------------------

void RefLaw::configure(const Motor& m, double Ts, const Table* t, const Options& o) {
  m_ = m;
  Ts_ = Ts;
  t_ = t;
  o_ = o;
  R_d_ = o.R_d >= 0 ? o.R_d : m.R_ohm;
  L_d_ = o.L_d > 0 ? o.L_d : m.L_H;
  cAz_ = t->col("Az11");
  cBz_ = t->col("Bz11");
  cLk_ = t->col("Lk11");
  cK_ = t->col("K11");
  cI0_ = t->col("I0");
  reset();
}

void RefLaw::reset() {
  zp_.fill(0);
  zf_.fill(0);
  nu_d_ = nu_q_ = x5_ = theta_ = u3_ = w_frame_ = we_g_ = 0;
  vff_d_ = vff_q_ = vr_d_ = vr_q_ = 0;
  I0_ = i_ref_ = 0;
  clipped_ = false;
  w_g_ = dw_g_ = 0;
  gov_on_ = false;
  R_hat_ = o_.r_init * m_.R_ohm;
  gam_ = L_d_ / (o_.l_init * m_.L_H);
  id_n_ = static_cast<long>(o_.start_id_s / Ts_ + 0.5);
  id_done_n_ = 0;
  id_ed_ = id_eq_ = id_xd_ = id_xq_ = id_sxy_ = id_sxx_ = id_sv_ = id_si_ = 0;
  id_dith_[0] = id_dith_[1] = 0;
  gc_prev_ = gam_ / o_.l_margin;
  gdot_ = 0;
  dith_ = 0;
  lfsr_ = 0x2545F491U;
  phi_d_ = phi_q_ = 0;
  e_d_f_ = e_q_f_ = i_d_f_ = i_q_f_ = w_f_ = w_r_f_ = w_rot_prev_ = 0;
  v_prev_d_ = v_prev_q_ = v_prev2_d_ = v_prev2_q_ = i_prev_d_ = i_prev_q_ = w_frame_prev_ = w_ref_in_ = 0;
  have_prev_ = false;
  n_ = 0;
  w_d_ = w_q_ = 0;
  for (int j = 0; j < 3; ++j) { wz_s_[j] = wz_bg_[j] = 0; wz_in_[j] = false; }
  inj_ph_ = inj_now_ = inj_prev_ = h_f_ = 0;
  for (auto& r : cph_) r[0] = r[1] = r[2] = 0;
}

StepOut RefLaw::step(const StepIn& in) {
  const double p = m_.p;
  // during the identification: its current loop acts; with id_shadow the observer runs beside it
  const bool shadow = n_ < id_n_;
  if (shadow && !o_.id_shadow) return ident_step(in);
  // The law's reference: the profile, or the governor's while it is active (see commit).
  double w = in.w_ref, i_ref = in.i_ref, di_ref = in.di_ref, w_sched = in.w_sched;
  if (shadow) {  // the identification holds the rotor at standstill whatever the profile does
    w = i_ref = di_ref = w_sched = 0;
  } else if (gov_on_) {
    w = w_g_;
    // (no J dw_g / KT term: the governor's acceleration follows the estimated speed, and that term
    // would close an algebraic loop through y_q; the model's d state takes -dw_g as a load)
    i_ref = m_.F_Nms * w_g_ / m_.KT_NmPerA;
    di_ref = m_.F_Nms * dw_g_ / m_.KT_NmPerA;
    w_sched = w_g_;
  } else {
    w_g_ = in.w_ref;
    dw_g_ = in.dw_ref;
  }
  w_ref_in_ = in.w_ref;
  const double we = p * w;
  we_g_ = we;
  t_->interp(w_sched, g_);
  const double* g = g_.data();
  auto Az = [&](int i, int j) { return g[cAz_ + 5 * i + j]; };
  auto Bz = [&](int i, int j) { return g[cBz_ + 3 * i + j]; };
  auto Lk = [&](int i, int j) { return g[cLk_ + 2 * i + j]; };
  auto K = [&](int i, int j) { return g[cK_ + 8 * i + j]; };
  const double I0 = g[cI0_];
  I0_ = I0;
  // d-current injection (R estimator): its value at samples k (the reference of y), k+1, k+2 and
  // at the middle of the interval the new voltage acts over (feedforward with its derivative)
  const double wi = 2 * M_PI * o_.r_inj_hz, Ai = shadow ? 0.0 : o_.r_inj_A;
  const double inj0 = Ai * std::sin(inj_ph_), inj1 = Ai * std::sin(inj_ph_ + wi * Ts_), inj2 = Ai * std::sin(inj_ph_ + 2 * wi * Ts_);
  const double injm = Ai * std::sin(inj_ph_ + 1.5 * wi * Ts_), dinjm = Ai * wi * std::cos(inj_ph_ + 1.5 * wi * Ts_);
  inj_now_ = inj0;
  i_ref_ = i_ref;
  const double phi = m_.phi_Wb;
  const double L_hat = L_d_ / gam_;  // the inductance estimate (gam = L_d / L_hat; 1 without the estimator)
  // feedforward at the design resistance (control/feedforward.h robust_voltage_ff), the inductive
  // terms with the estimate
  vff_d_ = R_d_ * (I0 + injm) + L_hat * dinjm - L_hat * we * i_ref;
  vff_q_ = R_d_ * i_ref + phi * we + L_hat * we * (I0 + injm) + L_hat * di_ref;
  // innovation; the inductance estimator (normalised LMS on the current innovation, regressor the
  // part of last period's predicted current change that scales with 1/L)
  // measurement offset (w_est 2): the observer and everything downstream see the corrected current
  const double i_d_m = o_.w_est == 2 ? in.i_d - w_d_ : in.i_d, i_q_m = o_.w_est == 2 ? in.i_q - w_q_ : in.i_q;
  i_meas_d_ = i_d_m;
  i_meas_q_ = i_q_m;
  const double r0 = i_d_m - I0 - inj0 - zp_[0], r1 = i_q_m - i_ref - zp_[1];
  // Offset estimate from the dead time: where the compensation assumed a phase current near zero,
  // an offset w shifts the current's true zero crossing, the compensation flips at the wrong time,
  // and the phase voltage is off by about 2/3 Vdc Td / (Ts/2) in the direction of w's component on
  // that phase (either crossing direction): the innovation there carries the sign of (w - w_hat).
  if ((o_.w_est == 1 || o_.w_est == 2) && n_ > id_n_ + 2) {
    const double band = o_.w_band_A;
    double gd = 0, gq = 0;
    for (int j = 0; j < 3; ++j) {
      const double ph = theta_ - j * (2.0 * M_PI / 3.0);  // phase j's axis at -ph in the law frame
      const double ux = std::cos(ph), uy = -std::sin(ph);
      const double g = std::max(0.0, 1.0 - std::fabs(cph_[1][j]) / band);  // computed at k-2: the interval [k-1, k]
      const double e = std::clamp(r0 * ux + r1 * uy, -o_.w_emax_A, o_.w_emax_A);
      gd += g * e * ux;
      gq += g * e * uy;
    }
    // the kick a given offset error makes lasts (error / slope) of the phase current at its zero:
    // the gain scales with that slope (|i| |w_e|, A/s) over the one at 0.4 A and 750 rpm
    const double slope = std::hypot(i_d_m, i_q_m) * std::fabs(w_frame_);
    const double gs = o_.w_slope ? std::clamp(slope / 31.0, 0.1, 4.0) : 1.0;
    w_d_ += o_.w_gain * gs * gd;
    w_q_ += o_.w_gain * gs * gq;
    const double m = std::hypot(w_d_, w_q_);
    if (m > o_.w_max_A) { w_d_ *= o_.w_max_A / m; w_q_ *= o_.w_max_A / m; }
  }
  if (o_.l_est == 1 && n_ > 2 && !shadow) {
    const double den = phi_d_ * phi_d_ + phi_q_ * phi_q_ + o_.l_eps * o_.l_eps;
    // r ~ (gam - gc_prev) phi: the estimate of gam is gc_prev + r phi / phi^2 (gc_prev: the gain the
    // law's own model used, gam / l_margin)
    const double tau = n_ * Ts_ < o_.l_start_s ? o_.l_tau_start_s : o_.l_tau_s;  // fast at the start
    const double e = (r0 * phi_d_ + r1 * phi_q_) / den + gc_prev_ - gam_;
    if (o_.l_track == 2) {  // second order (critically damped): no lag on a ramp of L
      gam_ += Ts_ * (2.0 / tau * e + gdot_);
      gdot_ += Ts_ / (tau * tau) * e;
    } else {
      gam_ += Ts_ / tau * e;
    }
    gam_ = std::clamp(gam_, L_d_ / (o_.l_max * m_.L_H), L_d_ / (o_.l_min * m_.L_H));
  }
  // correct
  for (int i = 0; i < 5; ++i) zf_[i] = zp_[i] + Lk(i, 0) * r0 + Lk(i, 1) * r1;
  // the law's inductance L_ctrl = l_margin L_hat (observer prediction and command alike, as the gain
  // tool checks the table: the plant/law ratio L / L_ctrl = 1 / l_margin when the estimate is right)
  const double gc = gam_ / o_.l_margin;
  gc_prev_ = gc;
  const double nk_d = gc * nu_d_, nk_q = gc * nu_q_;
  const double ne_d = nk_d, ne_q = nk_q;
  double U[3];
  const double z8[8] = {zf_[0], zf_[1], zf_[2], zf_[3], zf_[4], nk_d, nk_q, x5_};
  // start-up identification (the first id_s of RUN, at standstill): a low-gain current loop
  // without the delay compensation (the nu_prev columns), robust to any inductance, while the
  // inductance estimator converges
  const bool ident = n_ * Ts_ < o_.id_s;
  for (int i = 0; i < 3; ++i) {
    double s = 0;
    for (int j = 0; j < 8; ++j) s -= (ident && (j == 5 || j == 6) ? 0.0 : K(i, j)) * z8[j];
    U[i] = ident && i < 2 ? o_.id_gain * s : s;
  }
  u3_ = shadow ? 0.0 : U[2];  // (the identification holds the frame)
  // prediction z_p(k+1) = Az z_f + Bz [nu_K,prev; u3], the current rows' 1/L part scaled by gc
  // (the rotation of the frame, Az12, Az21, Bz13, Bz23, does not depend on L); the currents at
  // sample k+1 (start of the application interval) and at k+2 without the new command (its
  // effect: G nu)
  double zn[5], i1_d = 0, i1_q = 0, i2_d = 0, i2_q = 0;
  auto predict = [&](double u3) {
    for (int i = 0; i < 5; ++i) {
      double s = 0;
      for (int j = 0; j < 5; ++j) s += Az(i, j) * zf_[j];
      zn[i] = s + Bz(i, 0) * ne_d + Bz(i, 1) * ne_q + Bz(i, 2) * u3;
    }
    const double ind_d = Az(0, 1) * zf_[1] + Bz(0, 2) * u3, ind_q = Az(1, 0) * zf_[0] + Bz(1, 2) * u3;
    const double Ad = zn[0] - zf_[0] - ind_d - (Bz(0, 0) * ne_d + Bz(0, 1) * ne_q);  // A part, 1/L-scaled
    const double Aq = zn[1] - zf_[1] - ind_q - (Bz(1, 0) * ne_d + Bz(1, 1) * ne_q);
    zn[0] = zf_[0] + ind_d + gc * Ad + Bz(0, 0) * ne_d + Bz(0, 1) * ne_q;
    zn[1] = zf_[1] + ind_q + gc * Aq + Bz(1, 0) * ne_d + Bz(1, 1) * ne_q;
    if (o_.l_reg == 2) {  // the dither applied during this interval (known, independent of the rest)
      phi_d_ = Bz(0, 0) * dith_;  // (dith_ is still the one computed last period)
      phi_q_ = Bz(1, 0) * dith_;
    } else {
      const double ka = o_.l_reg == 0 ? 1.0 : 0.0;  // l_reg 1: the command's part only
      phi_d_ = ka * Ad + Bz(0, 0) * nu_d_ + Bz(0, 1) * nu_q_;
      phi_q_ = ka * Aq + Bz(1, 0) * nu_d_ + Bz(1, 1) * nu_q_;
    }
    i1_d = I0 + inj1 + zn[0];
    i1_q = i_ref + zn[1];
    i2_d = I0 + inj2 + Bz(0, 2) * u3;
    i2_q = i_ref + Bz(1, 2) * u3;
    for (int j = 0; j < 5; ++j) { i2_d += Az(0, j) * zn[j]; i2_q += Az(1, j) * zn[j]; }
  };
  predict(u3_);
  const double G00 = gc * Bz(0, 0), G01 = gc * Bz(0, 1), G10 = gc * Bz(1, 0), G11 = gc * Bz(1, 1);
  // the command in the plant's units: nu_cmd = nu_K / gc
  double nu_d = U[0] / gc, nu_q = U[1] / gc;
  // d-axis dither for the inductance estimator: +-l_dither_A of current change per period, signs
  // from a 31-bit LFSR (applied during [k+1, k+2]; the regressor of the innovation at k+2)
  double dith_now = 0;
  if (o_.l_reg == 2 && o_.l_dither_A > 0 && !shadow) {
    lfsr_ = (lfsr_ >> 1) ^ (-(lfsr_ & 1U) & 0x48000000U);
    dith_now = ((lfsr_ & 1U) ? 1.0 : -1.0) * o_.l_dither_A / (gc * Bz(0, 0));
    nu_d += dith_now;
  }
  // current limit: the predicted current at sample k+2 stays within i_lim (d axis first). While
  // limited (or the governor is active) the frame follows the rotor (u3 = p x3 + k delta): the
  // LQR would otherwise use the frame angle as a second torque actuator through I0.
  clipped_ = false;
  auto clip = [&]() {
    double id2 = i2_d + G00 * nu_d + G01 * nu_q, iq2 = i2_q + G10 * nu_d + G11 * nu_q;
    const double lim = o_.i_lim_A;
    if (!(id2 * id2 + iq2 * iq2 > lim * lim)) return false;
    const double dl = 0.9 * lim;
    id2 = std::clamp(id2, -dl, dl);
    const double ql = std::sqrt(lim * lim - id2 * id2);
    iq2 = std::clamp(iq2, -ql, ql);
    const double det = G00 * G11 - G01 * G10;
    const double rd = id2 - i2_d, rq = iq2 - i2_q;
    nu_d = (G11 * rd - G01 * rq) / det;
    nu_q = (-G10 * rd + G00 * rq) / det;
    return true;
  };
  if (o_.i_lim_A > 0 && !shadow) {
    clipped_ = clip();
    if ((clipped_ || gov_on_) && o_.gov_u3 > 0) {
      u3_ = p * zf_[2] + o_.gov_u3 * zf_[3];
      predict(u3_);
      if (clip()) clipped_ = true;
    }
  }
  dith_ = dith_now;
  // resistive compensation (R_hat - R_d - r_margin R) times the mean current of the application interval,
  // (i1 + i2 + G nu) / 2: v = v_ff + vR0 + M nu, M = L_d I + (R_hat - R_d) G / 2
  const double dR = R_hat_ - R_d_ - o_.r_margin * m_.R_ohm;
  vr_d_ = 0.5 * dR * (i1_d + i2_d);
  vr_q_ = 0.5 * dR * (i1_q + i2_q);
  M_[0] = L_d_ + 0.5 * dR * G00; M_[1] = 0.5 * dR * G01; M_[2] = 0.5 * dR * G10; M_[3] = L_d_ + 0.5 * dR * G11;
  w_frame_ = we + u3_;
  StepOut out;
  // the dead-time compensation's current: the predicted mean of [k+1, k+2], (i1 + i2 + G nu) / 2,
  // less the offset estimate (w_est 1; with w_est 2 the measurement is corrected already)
  out.i_dt_d = 0.5 * (i1_d + i2_d + G00 * nu_d + G01 * nu_q) - (o_.w_est == 1 || o_.w_est == 3 ? w_d_ : 0.0);
  out.i_dt_q = 0.5 * (i1_q + i2_q + G10 * nu_d + G11 * nu_q) - (o_.w_est == 1 || o_.w_est == 3 ? w_q_ : 0.0);
  {
    // the phase currents the compensation assumes over [k+1, k+2] (frame at its middle)
    const double th = theta_ + 1.5 * Ts_ * w_frame_;
    for (int j = 0; j < 3; ++j) { cph_[2][j] = cph_[1][j]; cph_[1][j] = cph_[0][j]; }
    for (int j = 0; j < 3; ++j) {
      const double ph = th - j * (2.0 * M_PI / 3.0);
      cph_[0][j] = out.i_dt_d * std::cos(ph) - out.i_dt_q * std::sin(ph);
    }
  }
  out.v_d = vff_d_ + vr_d_ + M_[0] * nu_d + M_[1] * nu_q;
  out.v_q = vff_q_ + vr_q_ + M_[2] * nu_d + M_[3] * nu_q;
  out.theta = theta_;
  out.w_frame = w_frame_;
  for (int i = 0; i < 5; ++i) zp_[i] = zn[i];  // z_p(k+1) (the commit keeps it)
  if (shadow) {  // the identification's voltage is what is applied (and what commit feeds back)
    const StepOut id = ident_step(in);
    out.v_d = id.v_d;
    out.v_q = id.v_q;
  }
  return out;
}

// Start-up identification (the first start_id_s of RUN, rotor held by the holding current at the
// aligned angle, frame fixed): PI current control to (I0, 0) with a +-dither on the d voltage.
// R_hat = mean v_d / mean i_d over the second part; 1/L_hat from the correlation of the d current
// steps with the dither (dither computed at k-2 acts over [k-1, k]). Then the observer-compensator
// starts from zero state with these estimates, its reference governed from 0 to omega*.
StepOut RefLaw::ident_step(const StepIn& in) {
  t_->interp(0.0, g_);
  const double I0 = g_[cI0_];
  const double L0 = m_.L_H, R0 = m_.R_ohm, wc = 2 * M_PI * 200.0;
  id_ed_ = I0 - in.i_d;
  id_eq_ = -in.i_q;
  lfsr_ = (lfsr_ >> 1) ^ (-(lfsr_ & 1U) & 0x48000000U);
  const double vd_dith = ((lfsr_ & 1U) ? 1.0 : -1.0) * o_.l_dither_A * L0 / Ts_;
  // the dither acting over [k-1, k] is the one computed two steps ago
  const double di = in.i_d - i_prev_d_;
  if (n_ >= 3) {
    id_sxy_ += di * id_dith_[1];
    id_sxx_ += id_dith_[1] * id_dith_[1];
  }
  id_dith_[1] = id_dith_[0];
  id_dith_[0] = vd_dith;
  i_prev_d_ = in.i_d;
  StepOut out;
  out.v_d = R0 * I0 + L0 * wc * id_ed_ + id_xd_ + vd_dith;
  out.v_q = L0 * wc * id_eq_ + id_xq_;
  out.theta = theta_;
  out.w_frame = 0;
  out.i_dt_d = in.i_d;
  out.i_dt_q = in.i_q;
  w_frame_ = 0;
  return out;
}

void RefLaw::ident_commit(double v_app_d, double v_app_q) {
  (void)v_app_q;
  const double R0 = m_.R_ohm, wc = 2 * M_PI * 200.0;
  id_xd_ += Ts_ * R0 * wc * id_ed_;
  id_xq_ += Ts_ * R0 * wc * id_eq_;
  if (n_ >= id_n_ / 3) {  // R: the last two thirds (the load (32) moves the held rotor at 5 Hz)
    id_sv_ += v_app_d - id_dith_[0];
    id_si_ += i_prev_d_;
  }
  ++n_;
  if (n_ == id_n_) {
    const double R = id_si_ > 0 ? id_sv_ / id_si_ : m_.R_ohm;
    R_hat_ = std::clamp(R, o_.r_min * m_.R_ohm, o_.r_max * m_.R_ohm);
    const double g = id_sxx_ > 0 ? id_sxy_ / (Ts_ * id_sxx_) : 1.0 / m_.L_H;  // 1/L
    const double L = std::clamp(1.0 / g, o_.l_min * m_.L_H, o_.l_max * m_.L_H);
    gam_ = L_d_ / L;
    gc_prev_ = gam_ / o_.l_margin;
    gdot_ = 0;
    if (!o_.id_shadow) {
      zp_.fill(0);
      zf_.fill(0);
      nu_d_ = nu_q_ = x5_ = 0;
    }
    gov_on_ = true;  // the reference returns from 0 to omega* with gov_acc
    w_g_ = dw_g_ = 0;
    have_prev_ = false;
    if (o_.verbose) std::fprintf(stderr, "hil_ref: identified R %.4g ohm, L %.4g H\n", R_hat_, L);
    id_done_n_ = n_;
  }
}

// Offset detector (w_est 3). The voltage equation's residual over [k-1, k] (u - R_hat i: the
// back-EMF plus every unmodelled voltage), per phase; away from a phase's current zero a slow
// background follows it (the EMF and its estimation errors are smooth), inside the zero's zone
// (the compensation's current within w_band_A) the excess over that background is summed: the
// dead-time compensation flipped at the wrong current by (w - w_hat) along that phase, which is
// a pulse of about 2/3 Vdc Td / (Ts/2) lasting (w - w_hat)/slope, of the sign of (w - w_hat)
// either crossing direction. At the zone's exit: w_hat += w_gain S slope / (2/3 Vdc Td 2/Ts) u.
void RefLaw::offset_detect(double ed, double eq, double i_mag, double w_frame) {
  const double th = theta_ - 0.5 * Ts_ * w_frame;  // the frame at the middle of [k-1, k]
  const double a_bg = Ts_ / (0.005 + Ts_);
  const double pulse_V = 0.32;  // 2/3 of Vdc Td / Ts at 48 V, 500 ns, 20 kHz: one edge's phase voltage
  for (int j = 0; j < 3; ++j) {
    const double ph = th - j * (2.0 * M_PI / 3.0);
    const double ux = std::cos(ph), uy = -std::sin(ph);
    const double e = ed * ux + eq * uy;
    // the compensation's current over [k-1, k]: the zone opens inside w_band_A and closes beyond
    // twice that (the dither and the limit cycles move the current in and out of the band)
    const double ic = std::fabs(cph_[2][j]);
    const bool in = wz_in_[j] ? ic < 2.0 * o_.w_band_A : ic < o_.w_band_A;
    if (in) {
      wz_s_[j] += (e - wz_bg_[j]) * Ts_;
      wz_in_[j] = true;
    } else {
      if (wz_in_[j]) {
        // (w_slope 2: a fixed 31 A/s, 0.4 A at 750 rpm, so that the fast crossings, whose pulse is
        // short against the detector's noise, move the estimate less)
        const double slope = o_.w_slope == 2 ? 31.0 : std::max(i_mag * std::fabs(w_frame), 0.5);  // A/s
        // (the residual is the believed voltage less the one that acted: an offset w - w_hat > 0
        // makes it negative)
        const double meas = -wz_s_[j] * slope / (2.0 * pulse_V);
        const double dw = std::clamp(o_.w_gain * meas, -o_.w_emax_A, o_.w_emax_A);
        w_d_ += dw * ux;
        w_q_ += dw * uy;
        const double m = std::hypot(w_d_, w_q_);
        if (m > o_.w_max_A) { w_d_ *= o_.w_max_A / m; w_q_ *= o_.w_max_A / m; }
        wz_in_[j] = false;
        wz_s_[j] = 0;
      }
      wz_bg_[j] += a_bg * (e - wz_bg_[j]);
    }
  }
}

void RefLaw::commit(double v_app_d, double v_app_q, bool limited) {
  if (n_ < id_n_ && !o_.id_shadow) {
    ident_commit(v_app_d, v_app_q);
    return;
  }
  const double L = L_d_ / gam_;
  // the applied nu (anti-windup: the observer is fed what was applied)
  {
    const double ed = v_app_d - vff_d_ - vr_d_, eq = v_app_q - vff_q_ - vr_q_;
    const double det = M_[0] * M_[3] - M_[1] * M_[2];
    nu_d_ = (M_[3] * ed - M_[1] * eq) / det;
    nu_q_ = (-M_[2] * ed + M_[0] * eq) / det;
  }
  if (n_ < id_n_) {  // shadow observer: fed the identification's voltage; the frame stays
    ident_commit(v_app_d, v_app_q);
    return;
  }
  theta_ = std::remainder(theta_ + Ts_ * w_frame_, 2 * M_PI);
  x5_ += Ts_ * u3_;
  ++n_;
  inj_ph_ = std::remainder(inj_ph_ + 2 * M_PI * o_.r_inj_hz * Ts_, 2 * M_PI);

  // ---- R estimator: EMF magnitude (|e| = phi |w_e|) by a Gauss-Newton step on filtered values.
  // The interval [k-1, k] between the last two samples carried the voltage computed two periods
  // ago (applied from k-1 to k, frame at its middle); e = v - R i - L di/dt - j w L i there.
  if (o_.r_est != 0) {
    const double id = i_meas_d_, iq = i_meas_q_;
    if (have_prev_) {
      const double ib_d = 0.5 * (id + i_prev_d_), ib_q = 0.5 * (iq + i_prev_q_);
      const double w = w_frame_prev_;  // the frame speed over [k-1, k]
      const double u_d = v_prev2_d_ - L * (id - i_prev_d_) / Ts_ + w * L * ib_q;
      const double u_q = v_prev2_q_ - L * (iq - i_prev_q_) / Ts_ - w * L * ib_d;
      if (o_.w_est == 3 && n_ > id_n_ + 2) {  // (less the back-EMF along the observer's angle)
        const double dl = zf_[3], we_r = w_rot_prev_;
        offset_detect(u_d - R_hat_ * ib_d + m_.phi_Wb * we_r * std::sin(dl), u_q - R_hat_ * ib_q - m_.phi_Wb * we_r * std::cos(dl),
                      std::hypot(ib_d, ib_q), w);
      }
      const double a = Ts_ / (o_.r_filt_s + Ts_);
      e_d_f_ += a * (u_d - e_d_f_);
      e_q_f_ += a * (u_q - e_q_f_);
      i_d_f_ += a * (ib_d - i_d_f_);
      i_q_f_ += a * (ib_q - i_q_f_);
      w_f_ += a * (w - w_f_);
      w_r_f_ += a * (w_rot_prev_ - w_r_f_);
      h_f_ += a * (0.5 * (inj_now_ + inj_prev_) - h_f_);  // the injection over [k-1, k], filtered like i_bar
      const double w_emf = o_.r_speed == 1 ? w_r_f_ : w_f_;
      if (o_.r_est == 3 && o_.r_inj_A > 0 && n_ > id_n_ + static_cast<long>(5 * o_.r_filt_s / Ts_)) {
        // injection correlation: the d voltage residual's component at the injection is R - R_hat
        // times the injected current, whatever the (slow) angle and speed errors are
        // (less the back-EMF along the observer's angle error, which the injection moves a little
        // through the torque it makes when delta != 0)
        const double ed = e_d_f_ - R_hat_ * i_d_f_ + m_.phi_Wb * w_emf * std::sin(zf_[3]);
        R_hat_ += Ts_ / o_.r_tau_s * ed * h_f_ / (0.5 * o_.r_inj_A * o_.r_inj_A);
        R_hat_ = std::clamp(R_hat_, o_.r_min * m_.R_ohm, o_.r_max * m_.R_ohm);
      } else if (o_.r_est == 2 && n_ > static_cast<long>(5 * o_.r_filt_s / Ts_)) {
        // EMF consistency: the voltage equation's EMF against phi w_frame in the direction of the
        // observer's angle error (the frame speed is the rotor's speed on average while
        // synchronous); regressed on the current by normalised LMS.
        const double ed = e_d_f_ - R_hat_ * i_d_f_, eq = e_q_f_ - R_hat_ * i_q_f_;
        const double dl = zf_[3];
        const double epd = ed + m_.phi_Wb * w_emf * std::sin(dl), epq = eq - m_.phi_Wb * w_emf * std::cos(dl);
        // below r_w_min (electrical rad/s) the q axis is left out: there the frame's speed differs
        // from the rotor's by a large fraction (the rotor swings under load), and the q EMF with it
        const double kq = std::fabs(w_f_) >= o_.r_w_min ? 1.0 : 0.0;
        const double dR = (epd * i_d_f_ + kq * epq * i_q_f_) / (i_d_f_ * i_d_f_ + kq * i_q_f_ * i_q_f_ + o_.r_lambda);
        R_hat_ += Ts_ / o_.r_tau_s * dR;
        R_hat_ = std::clamp(R_hat_, o_.r_min * m_.R_ohm, o_.r_max * m_.R_ohm);
      } else if (std::fabs(w_f_) >= o_.r_w_min && n_ > static_cast<long>(5 * o_.r_filt_s / Ts_)) {
        const double ed = e_d_f_ - R_hat_ * i_d_f_, eq = e_q_f_ - R_hat_ * i_q_f_;
        const double rho = ed * ed + eq * eq - m_.phi_Wb * m_.phi_Wb * w_f_ * w_f_;
        const double J = -2.0 * (ed * i_d_f_ + eq * i_q_f_);
        const double dR = -J * rho / (J * J + o_.r_lambda);
        R_hat_ += Ts_ / o_.r_tau_s * dR;
        R_hat_ = std::clamp(R_hat_, o_.r_min * m_.R_ohm, o_.r_max * m_.R_ohm);
      }
    }
    i_prev_d_ = id;
    i_prev_q_ = iq;
    have_prev_ = true;
  }
  v_prev2_d_ = v_prev_d_;
  v_prev2_q_ = v_prev_q_;
  v_prev_d_ = v_app_d;
  v_prev_q_ = v_app_q;
  w_frame_prev_ = w_frame_;
  inj_prev_ = inj_now_;
  w_rot_prev_ = we_g_ + m_.p * zf_[2];

  // ---- governor: while the law is current or voltage limited its reference follows the
  // estimated speed (so the deviation model stays valid and x5 does not wind up); afterwards it
  // returns to omega* with a bounded acceleration.
  if (trace_ != nullptr && trace_n_++ % trace_dec_ == 0) {
    if (trace_n_ == 1) std::fprintf(trace_, "n,L_hat,R_hat,a,b,x3,delta,d,nu_d,nu_q,x5,u3,w_g,gov,clip,lim,e_d,e_q,i_d_f,i_q_f,w_f,w_d,w_q\n");
    std::fprintf(trace_, "%ld,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%d,%d,%d,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g\n", n_, L_d_ / gam_, R_hat_,
                 zf_[0], zf_[1], zf_[2], zf_[3], zf_[4], nu_d_, nu_q_, x5_, u3_, w_g_, gov_on_ ? 1 : 0, clipped_ ? 1 : 0,
                 limited ? 1 : 0, e_d_f_ - R_hat_ * i_d_f_, e_q_f_ - R_hat_ * i_q_f_, i_d_f_, i_q_f_, w_f_, w_d_, w_q_);
  }
  if (o_.governor) {
    const bool lim_now = clipped_ || limited;
    double dw;
    if (lim_now) {
      dw = zf_[2] / o_.gov_tau_s;
      gov_on_ = true;
    } else if (gov_on_) {
      dw = std::clamp(w_ref_in_ - w_g_, -o_.gov_acc * Ts_, o_.gov_acc * Ts_) / Ts_;
    } else {
      dw = 0;
    }
    if (gov_on_) {
      const double wn = w_g_ + Ts_ * dw;
      dw_g_ = dw;
      w_g_ = wn;
      if (!lim_now && std::fabs(w_g_ - w_ref_in_) <= o_.gov_acc * Ts_ * Ts_) gov_on_ = false;
    }
  }
}

}  // namespace hinf::ref
