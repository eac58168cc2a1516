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
    char* end = nullptr;
    const double x = std::strtod(v.c_str(), &end);
    if (end == v.c_str() || *end != '\0') throw std::runtime_error("HINF_REF_OPTS: key '" + k + "': bad number '" + v + "'");
    if (k == "R_d") o.R_d = x;
    else if (k == "r_est") o.r_est = static_cast<int>(x);
    else if (k == "r_tau_s") o.r_tau_s = x;
    else if (k == "r_filt_s") o.r_filt_s = x;
    else if (k == "r_w_min") o.r_w_min = x;
    else if (k == "r_lambda") o.r_lambda = x;
    else if (k == "r_min") o.r_min = x;
    else if (k == "r_max") o.r_max = x;
    else if (k == "i_lim_A") o.i_lim_A = x;
    else if (k == "governor") o.governor = static_cast<int>(x);
    else if (k == "gov_tau_s") o.gov_tau_s = x;
    else if (k == "gov_acc") o.gov_acc = x;
    else if (k == "verbose") o.verbose = static_cast<int>(x);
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
  R_hat_ = m_.R_ohm;
  e_d_f_ = e_q_f_ = i_d_f_ = i_q_f_ = w_f_ = 0;
  v_prev_d_ = v_prev_q_ = v_prev2_d_ = v_prev2_q_ = i_prev_d_ = i_prev_q_ = w_frame_prev_ = w_ref_in_ = 0;
  have_prev_ = false;
  n_ = 0;
}

StepOut RefLaw::step(const StepIn& in) {
  const double p = m_.p;
  // The law's reference: the profile, or the governor's while it is active (see commit).
  double w = in.w_ref, i_ref = in.i_ref, di_ref = in.di_ref, w_sched = in.w_sched;
  if (gov_on_) {
    w = w_g_;
    i_ref = (m_.F_Nms * w_g_ + m_.J_kgm2 * dw_g_) / m_.KT_NmPerA;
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
  i_ref_ = i_ref;
  i_meas_d_ = in.i_d;
  i_meas_q_ = in.i_q;
  const double L = m_.L_H, phi = m_.phi_Wb;
  // feedforward at the design resistance (control/feedforward.h robust_voltage_ff)
  vff_d_ = R_d_ * I0 - L * we * i_ref;
  vff_q_ = R_d_ * i_ref + phi * we + L * we * I0 + L * di_ref;
  // correct
  const double r0 = in.i_d - I0 - zp_[0], r1 = in.i_q - i_ref - zp_[1];
  for (int i = 0; i < 5; ++i) zf_[i] = zp_[i] + Lk(i, 0) * r0 + Lk(i, 1) * r1;
  // control
  double U[3];
  const double z8[8] = {zf_[0], zf_[1], zf_[2], zf_[3], zf_[4], nu_d_, nu_q_, x5_};
  for (int i = 0; i < 3; ++i) {
    double s = 0;
    for (int j = 0; j < 8; ++j) s -= K(i, j) * z8[j];
    U[i] = s;
  }
  u3_ = U[2];
  // current at the start of the application interval (sample k+1), model prediction
  double zn[5];
  for (int i = 0; i < 5; ++i) {
    double s = 0;
    for (int j = 0; j < 5; ++j) s += Az(i, j) * zf_[j];
    zn[i] = s + Bz(i, 0) * nu_d_ + Bz(i, 1) * nu_q_ + Bz(i, 2) * u3_;
  }
  const double ic_d = I0 + zn[0], ic_q = i_ref + zn[1];
  // current limit: the predicted current at sample k+2 is zn2 = C (Az zn + Bz [nu; u3]) + op
  double nu_d = U[0], nu_q = U[1];
  clipped_ = false;
  if (o_.i_lim_A > 0) {
    double a0 = I0, b0 = i_ref;  // absolute current without nu
    for (int j = 0; j < 5; ++j) { a0 += Az(0, j) * zn[j]; b0 += Az(1, j) * zn[j]; }
    a0 += Bz(0, 2) * u3_;
    b0 += Bz(1, 2) * u3_;
    const double G00 = Bz(0, 0), G01 = Bz(0, 1), G10 = Bz(1, 0), G11 = Bz(1, 1);
    double id2 = a0 + G00 * nu_d + G01 * nu_q, iq2 = b0 + G10 * nu_d + G11 * nu_q;
    const double lim = o_.i_lim_A;
    if (id2 * id2 + iq2 * iq2 > lim * lim) {
      clipped_ = true;
      // d axis first (the holding current), the q axis takes what is left
      const double dl = 0.9 * lim;
      id2 = std::clamp(id2, -dl, dl);
      const double ql = std::sqrt(lim * lim - id2 * id2);
      iq2 = std::clamp(iq2, -ql, ql);
      const double det = G00 * G11 - G01 * G10;
      const double rd = id2 - a0, rq = iq2 - b0;
      nu_d = (G11 * rd - G01 * rq) / det;
      nu_q = (-G10 * rd + G00 * rq) / det;
    }
  }
  // resistive compensation: the estimate's difference from the design resistance
  vr_d_ = (R_hat_ - R_d_) * ic_d;
  vr_q_ = (R_hat_ - R_d_) * ic_q;
  w_frame_ = we + u3_;
  StepOut out;
  out.v_d = vff_d_ + L * nu_d + vr_d_;
  out.v_q = vff_q_ + L * nu_q + vr_q_;
  out.theta = theta_;
  out.w_frame = w_frame_;
  for (int i = 0; i < 5; ++i) zp_[i] = zn[i];  // z_p(k+1) (the commit keeps it)
  return out;
}

void RefLaw::commit(double v_app_d, double v_app_q, bool limited) {
  const double L = m_.L_H;
  // the applied nu (anti-windup: the observer is fed what was applied)
  nu_d_ = (v_app_d - vff_d_ - vr_d_) / L;
  nu_q_ = (v_app_q - vff_q_ - vr_q_) / L;
  theta_ = std::remainder(theta_ + Ts_ * w_frame_, 2 * M_PI);
  x5_ += Ts_ * u3_;
  ++n_;

  // ---- R estimator: EMF magnitude (|e| = phi |w_e|) by a Gauss-Newton step on filtered values.
  // The interval [k-1, k] between the last two samples carried the voltage computed two periods
  // ago (applied from k-1 to k, frame at its middle); e = v - R i - L di/dt - j w L i there.
  if (o_.r_est == 1) {
    const double id = i_meas_d_, iq = i_meas_q_;
    if (have_prev_) {
      const double ib_d = 0.5 * (id + i_prev_d_), ib_q = 0.5 * (iq + i_prev_q_);
      const double w = w_frame_prev_;  // the frame speed over [k-1, k]
      const double u_d = v_prev2_d_ - L * (id - i_prev_d_) / Ts_ + w * L * ib_q;
      const double u_q = v_prev2_q_ - L * (iq - i_prev_q_) / Ts_ - w * L * ib_d;
      const double a = Ts_ / (o_.r_filt_s + Ts_);
      e_d_f_ += a * (u_d - e_d_f_);
      e_q_f_ += a * (u_q - e_q_f_);
      i_d_f_ += a * (ib_d - i_d_f_);
      i_q_f_ += a * (ib_q - i_q_f_);
      w_f_ += a * (w - w_f_);
      if (std::fabs(w_f_) >= o_.r_w_min && n_ > static_cast<long>(5 * o_.r_filt_s / Ts_)) {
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

  // ---- governor: while the law is current or voltage limited its reference follows the
  // estimated speed (so the deviation model stays valid and x5 does not wind up); afterwards it
  // returns to omega* with a bounded acceleration.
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
