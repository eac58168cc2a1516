#include "robust.h"

#include <cctype>
#include <cmath>
#include <cstdarg>
#include <filesystem>
#include <sstream>

#include "control/gain_table.h"
#include "riccati.h"

namespace hinf::gains {

std::string fmtv(const char* f, ...);  // run.cpp

namespace {

constexpr int kNe = 5;  // estimated states: a, b, x3, delta, d
constexpr int kNz = 8;  // control states: a, b, x3, delta, d, nu_prev_d, nu_prev_q, x5
constexpr int kNu = 3;  // inputs: nu_d, nu_q, u3
const char* kStateName[kNz] = {"a", "b", "x3", "delta", "d", "nu_prev_d", "nu_prev_q", "x5"};

double raised_cosine_down(double x, double x_full, double x_zero) {
  if (x <= x_full) return 1.0;
  if (x >= x_zero) return 0.0;
  return 0.5 * (1.0 + std::cos(M_PI * (x - x_full) / (x_zero - x_full)));
}

// Scheduled operating point.
struct OpPoint {
  double w0, I0, i0, we_emf;
};
OpPoint op_point(const Design& d, double w0) {
  const RobustController& c = d.robust;
  const Motor& m = d.motor;
  OpPoint o;
  o.w0 = w0;
  // holding current at low speed, tapering to the running floor (which keeps the current vector
  // off zero at a load zero crossing: there the dead time is least predictable)
  o.I0 = c.run_current_A + (c.hold_current_A - c.run_current_A) * raised_cosine_down(std::abs(w0), c.hold_full_radps, c.hold_zero_radps);
  o.i0 = m.F_Nms * w0 / m.KT_NmPerA;
  o.we_emf = m.pole_pairs * w0 * (1.0 - raised_cosine_down(std::abs(w0), c.emf_start_radps, c.emf_full_radps));
  return o;
}

// Continuous model of the estimated states in the controller's frame (README.md, "The robust
// design"), for a plant with resistance R, inductance L, and the controller's assumed inductance
// L_ctrl (v = L_ctrl nu). full_emf: the back-EMF angle term of the real motor (p w0), not the
// design model's tapered one.
void continuous_model(const Design& d, const OpPoint& o, double R, double L, double L_ctrl, Mat& A, Mat& B,
                      bool full_emf = false) {
  const Motor& m = d.motor;
  const double p = m.pole_pairs, w0e = p * o.w0, k = L_ctrl / L;
  A = Mat::Zero(kNe, kNe);
  B = Mat::Zero(kNe, kNu);
  // a' = -(R/L) a + w0e b + (phi/L) we_emf delta + i0 u3 + nu_d
  A(0, 0) = -R / L; A(0, 1) = w0e; A(0, 3) = m.phi_Wb / L * (full_emf ? w0e : o.we_emf);
  B(0, 0) = k; B(0, 2) = o.i0;
  // b' = -(R/L) b - w0e a - (phi/L) p x3 - I0 u3 + nu_q
  A(1, 1) = -R / L; A(1, 0) = -w0e; A(1, 2) = -m.phi_Wb / L * p;
  B(1, 1) = k; B(1, 2) = -o.I0;
  // x3' = (KT/J) b - (F/J) x3 - (KT/J) I0 delta - d
  A(2, 1) = m.KT_NmPerA / m.J_kgm2; A(2, 2) = -m.F_Nms / m.J_kgm2;
  A(2, 3) = -m.KT_NmPerA / m.J_kgm2 * o.I0; A(2, 4) = -1.0;
  // delta' = p x3 - u3
  A(3, 2) = p; B(3, 2) = -1.0;
  // d' = -lambda_d d
  A(4, 4) = -d.robust.lambda_d_per_s;
}

struct RobustPoint {
  double w0 = 0;
  OpPoint op;
  Mat Az, Bz, Lk, K;  // 5x5, 5x3, 5x2, 3x8
  double res_filter = 0, res_control = 0, agree_filter = 0, agree_control = 0;
  int it_filter = 0, it_control = 0;
  double rho = 0, rho_noest = 0;
  double load_dc_radps_per_Nm = 0, load_5Hz_radps_per_Nm = 0;
  double rho_R_minus = 0, rho_R_plus = 0, rho_L_minus = 0, rho_L_plus = 0;
};

// Discrete model (exact ZOH) of the estimated states: e+ = Az e + Bz [nu_prev; u3].
void discrete_model(const Design& d, const OpPoint& o, double R, double L, double L_ctrl, double Ts, Mat& Az, Mat& Bz,
                    bool full_emf = false) {
  Mat A, B;
  continuous_model(d, o, R, L, L_ctrl, A, B, full_emf);
  zoh(A, B, Ts, Az, Bz);
}

// Closed loop: true plant (Azt, Bzt) with the one-period delay, controller (Az, Bz, Lk, K).
// State: [e (5), nu_prev (2), x5 (1), z_p (5)].
Mat closed_loop(const Mat& Azt, const Mat& Bzt, const Mat& Az, const Mat& Bz, const Mat& Lk,
                const Mat& K, double Ts) {
  const int n = 13;
  Mat C = Mat::Zero(2, kNe);
  C(0, 0) = C(1, 1) = 1.0;
  // z_f = (I - Lk C) z_p + Lk C e ; U = -K [z_f; nu_prev; x5]
  // U as a linear map of the loop state: Ux = -Ke (Lk C e + (I - Lk C) z_p) - Kn nu_prev - K5 x5.
  const Mat Ke = K.leftCols(kNe), Kn = K.middleCols(kNe, 2), K5 = K.rightCols(1);
  Mat U = Mat::Zero(kNu, n);
  U.block(0, 0, kNu, kNe) = -Ke * Lk * C;
  U.block(0, 8, kNu, kNe) = -Ke * (Mat::Identity(kNe, kNe) - Lk * C);
  U.block(0, 5, kNu, 2) = -Kn;
  U.block(0, 7, kNu, 1) = -K5;
  Mat Zf = Mat::Zero(kNe, n);
  Zf.block(0, 0, kNe, kNe) = Lk * C;
  Zf.block(0, 8, kNe, kNe) = Mat::Identity(kNe, kNe) - Lk * C;
  Mat M = Mat::Zero(n, n);
  // e+ = Azt e + Bzt_nu nu_prev + Bzt_u u3
  M.block(0, 0, kNe, kNe) = Azt;
  M.block(0, 5, kNe, 2) += Bzt.leftCols(2);
  M.block(0, 0, kNe, n) += Bzt.rightCols(1) * U.row(2);
  // nu_prev+ = nu (U rows 0, 1)
  M.block(5, 0, 2, n) = U.topRows(2);
  // x5+ = x5 + Ts u3
  M(7, 7) += 1.0;
  M.row(7) += Ts * U.row(2);
  // z_p+ = Az z_f + Bz_nu nu_prev + Bz_u u3
  M.block(8, 0, kNe, n) = Az * Zf + Bz.rightCols(1) * U.row(2);
  M.block(8, 5, kNe, 2) += Bz.leftCols(2);
  return M;
}

struct Controller {
  Mat Az, Bz, Lk, K;
  double res_f, res_c, agree_f, agree_c;
  int it_f, it_c;
};

Controller design_point(const Design& d, const OpPoint& o, double Ts, bool second, const std::string& where) {
  const RobustController& c = d.robust;
  const Motor& m = d.motor;
  Controller r{};
  Mat A, B;
  continuous_model(d, o, c.design_R_ohm, m.L_H, m.L_H, A, B);
  zoh(A, B, Ts, r.Az, r.Bz);
  // Filter DARE (dual): process noise by Van Loan, measurement noise meas_noise^2 I.
  const Mat W = c.W_process.asDiagonal();
  const Mat Qd = van_loan_noise(A, W, Ts);
  Mat C = Mat::Zero(2, kNe);
  C(0, 0) = C(1, 1) = 1.0;
  const Mat V = (c.meas_noise_A * c.meas_noise_A) * Mat::Identity(2, 2);
  // Scale the states so the DARE entries are O(1): x = S xs.
  Vec s(kNe);
  for (int i = 0; i < kNe; ++i) s(i) = std::sqrt(std::max(Qd(i, i), 1e-30));
  const Mat S = s.asDiagonal(), Si = s.cwiseInverse().asDiagonal();
  const std::string wf = "filter DARE at " + where;
  const DareResult f = dare_sda((Si * r.Az * S).transpose(), (C * S).transpose(), Si * Qd * Si, V, wf);
  const Mat Pf = S * f.X * S;
  r.res_f = dare_residual_rel(r.Az.transpose(), C.transpose(), Qd, V, Pf);
  r.it_f = f.iterations;
  r.Lk = Pf * C.transpose() * (C * Pf * C.transpose() + V).inverse();
  if (second) {
    // Newton-Hewer from the gain of a different problem (measurement noise x10).
    const Mat As = (Si * r.Az * S).transpose(), Bs_f = (C * S).transpose(), Qs = Si * Qd * Si;
    const DareResult f10 = dare_sda(As, Bs_f, Qs, 10.0 * V, wf + " (start for the second method)");
    const Mat K0 = (10.0 * V + Bs_f.transpose() * f10.X * Bs_f).ldlt().solve(Bs_f.transpose() * f10.X * As);
    const Mat P2 = S * dare_newton_hewer(As, Bs_f, Qs, V, K0, wf + " (second method)") * S;
    const Mat L2 = P2 * C.transpose() * (C * P2 * C.transpose() + V).inverse();
    r.agree_f = (L2 - r.Lk).cwiseAbs().maxCoeff() / r.Lk.cwiseAbs().maxCoeff();
  }
  // Control DARE on z = (e, nu_prev, x5).
  Mat Ac = Mat::Zero(kNz, kNz), Bc = Mat::Zero(kNz, kNu);
  Ac.topLeftCorner(kNe, kNe) = r.Az;
  Ac.block(0, kNe, kNe, 2) = r.Bz.leftCols(2);
  Ac(7, 7) = 1.0;
  Bc.block(0, 2, kNe, 1) = r.Bz.rightCols(1);
  Bc(5, 0) = Bc(6, 1) = 1.0;
  Bc(7, 2) = Ts;
  Mat Q = Mat::Zero(kNz, kNz);
  Q(0, 0) = Q(1, 1) = c.q_ab;
  Q(2, 2) = c.q_x3;
  Q(3, 3) = c.q_delta;
  Vec th = Vec::Zero(kNz);
  th(3) = th(7) = 1.0;  // delta + x5 = theta - theta*
  Q += c.q_theta * th * th.transpose();
  Mat Rw = Mat::Zero(kNu, kNu);
  Rw(0, 0) = Rw(1, 1) = c.r_nu;
  Rw(2, 2) = c.r_u3;
  // Scale inputs so R = I (r_nu ~ 1e-9).
  const Vec ru = Rw.diagonal().cwiseSqrt();
  const Mat Bs = Bc * ru.cwiseInverse().asDiagonal();
  const std::string wc = "control DARE at " + where;
  const DareResult k = dare_sda(Ac, Bs, Q, Mat::Identity(kNu, kNu), wc);
  r.res_c = dare_residual_rel(Ac, Bs, Q, Mat::Identity(kNu, kNu), k.X);
  r.it_c = k.iterations;
  const Mat Ks = (Mat::Identity(kNu, kNu) + Bs.transpose() * k.X * Bs).ldlt().solve(Bs.transpose() * k.X * Ac);
  r.K = ru.cwiseInverse().asDiagonal() * Ks;
  if (second) {
    // Newton-Hewer from the gain of a different problem (input weights x10).
    const Mat I10 = 10.0 * Mat::Identity(kNu, kNu);
    const DareResult k10 = dare_sda(Ac, Bs, Q, I10, wc + " (start for the second method)");
    const Mat K0 = (I10 + Bs.transpose() * k10.X * Bs).ldlt().solve(Bs.transpose() * k10.X * Ac);
    const Mat X2 = dare_newton_hewer(Ac, Bs, Q, Mat::Identity(kNu, kNu), K0, wc + " (second method)");
    const Mat K2 = ru.cwiseInverse().asDiagonal() *
                   (Mat::Identity(kNu, kNu) + Bs.transpose() * X2 * Bs).ldlt().solve(Bs.transpose() * X2 * Ac);
    r.agree_c = (K2 - r.K).cwiseAbs().maxCoeff() / r.K.cwiseAbs().maxCoeff();
  }
  if (second && !(r.agree_f < 1e-6 && r.agree_c < 1e-6)) {
    throw CheckError(where + ": the two DARE methods disagree (filter " + fmtv("%.3g", r.agree_f) +
                     ", control " + fmtv("%.3g", r.agree_c) + "): solution not trustworthy");
  }
  if (!(r.res_f < 1e-9 && r.res_c < 1e-9)) {
    throw CheckError(where + ": DARE residual too large (filter " + fmtv("%.3g", r.res_f) + ", control " + fmtv("%.3g", r.res_c) + ")");
  }
  const double rc = spectral_radius(Ac - Bc * r.K);
  const double rf = spectral_radius(r.Az - r.Az * r.Lk * C);
  if (!(rc < 1.0)) throw CheckError(wc + ": state feedback not stabilising (spectral radius " + fmtv("%.6f", rc) + ")");
  if (!(rf < 1.0)) throw CheckError(wf + ": estimator not stable (spectral radius " + fmtv("%.6f", rf) + ")");
  return r;
}

std::vector<double> entries_of(const Controller& c, double I0) {
  std::vector<double> v;
  for (const Mat* M : {&c.Az, &c.Bz, &c.Lk, &c.K})
    for (int i = 0; i < M->rows(); ++i)
      for (int j = 0; j < M->cols(); ++j) v.push_back((*M)(i, j));
  v.push_back(I0);
  return v;
}
Controller from_entries(const std::vector<double>& v) {
  Controller c{};
  c.Az.resize(kNe, kNe); c.Bz.resize(kNe, kNu); c.Lk.resize(kNe, 2); c.K.resize(kNu, kNz);
  size_t q = 0;
  for (Mat* M : {&c.Az, &c.Bz, &c.Lk, &c.K})
    for (int i = 0; i < M->rows(); ++i)
      for (int j = 0; j < M->cols(); ++j) (*M)(i, j) = v[q++];
  return c;
}

// Spectral radius of the sampled closed loop: the real motor (full back-EMF; resistance R as the
// table sees it, i.e. after the firmware's (R_hat - R_design) i compensation; inductance L) with
// the controller c.
double rho_with_plant(const Design& d, const OpPoint& o, const Controller& c, double R, double L, double Ts) {
  Mat Azt, Bzt;
  discrete_model(d, o, R, L, d.motor.L_H, Ts, Azt, Bzt, true);
  return spectral_radius(closed_loop(Azt, Bzt, c.Az, c.Bz, c.Lk, c.K, Ts));
}

// Speed error per N m of load torque entering the real motor's x3' = ... - TL/J (not through
// the d model), plant (R, L) as in rho_with_plant: DC gain and gain at 5 Hz (the load (32) is
// 15e-3 sin(10 pi t) N m).
void load_rejection(const Design& d, const OpPoint& o, const Controller& c, double R, double L, double Ts, double& dc,
                    double& g5) {
  Mat Azt, Bzt;
  discrete_model(d, o, R, L, d.motor.L_H, Ts, Azt, Bzt, true);
  const Mat M = closed_loop(Azt, Bzt, c.Az, c.Bz, c.Lk, c.K, Ts);
  Mat A, B;
  continuous_model(d, o, R, L, d.motor.L_H, A, B, true);
  Mat Bw = Mat::Zero(kNe, 1);
  Bw(2, 0) = -1.0 / d.motor.J_kgm2;
  Mat Phi, Gw;
  zoh(A, Bw, Ts, Phi, Gw);
  Mat Bcl = Mat::Zero(13, 1);
  Bcl.topRows(kNe) = Gw;
  const Mat I = Mat::Identity(13, 13);
  dc = std::abs((I - M).partialPivLu().solve(Bcl)(2, 0));
  const std::complex<double> z = std::exp(std::complex<double>(0, 10 * M_PI * Ts));
  const Eigen::MatrixXcd Mz = z * I.cast<std::complex<double>>() - M.cast<std::complex<double>>();
  g5 = std::abs(Mz.partialPivLu().solve(Bcl.cast<std::complex<double>>())(2, 0));
}

// The declared uncertainty box ([robustness]) as the table sees it. Resistance: R_design + R - R_hat,
// with an estimate the error band R_design -+ R_hat_error R_nominal, without one (R_hat =
// R_nominal) the plant's box R_design + R - R_nominal. Inductance (the tool's controller keeps the
// nominal L, so the plant's L over the law's is what matters): with an estimate L_nominal / band,
// without one the plant's box. stuck: the box a stuck estimate gives (R_hat, L_ctrl nominal).
struct Box {
  double Re_lo, Re_hi, L_lo, L_hi;  // ohm, H
};
Box effective_box(const Design& d, bool stuck) {
  const Robustness& b = d.box;
  const double R0 = d.motor.R_ohm, Rd = d.robust.design_R_ohm, L0 = d.motor.L_H;
  Box x{Rd + R0 * (b.R_lo - 1.0), Rd + R0 * (b.R_hi - 1.0), L0 * b.L_lo, L0 * b.L_hi};
  if (!stuck && b.R_hat_error > 0) { x.Re_lo = Rd - R0 * b.R_hat_error; x.Re_hi = Rd + R0 * b.R_hat_error; }
  if (!stuck && b.Lb_hi > 0) { x.L_lo = L0 / b.Lb_hi; x.L_hi = L0 / b.Lb_lo; }
  return x;
}
bool has_estimators(const Design& d) { return d.box.R_hat_error > 0 || d.box.Lb_hi > 0; }
constexpr int kBoxSteps = 5;  // lattice per axis (corners, edges, centre)

std::string base_name(const std::string& p) { return std::filesystem::path(p).filename().string(); }

}  // namespace

std::vector<std::string> robust_entry_names() {
  std::vector<std::string> names;
  auto add_mat = [&](const char* nm, int r, int c) {
    for (int i = 0; i < r; ++i)
      for (int j = 0; j < c; ++j) names.push_back(fmtv("%s%d%d", nm, i + 1, j + 1));
  };
  add_mat("Az", kNe, kNe);
  add_mat("Bz", kNe, kNu);
  add_mat("Lk", kNe, 2);
  add_mat("K", kNu, kNz);
  names.push_back("I0");
  return names;
}

std::vector<double> robust_table_row(const Design& d, double w0, const std::string& where) {
  const OpPoint o = op_point(d, w0);
  return entries_of(design_point(d, o, 1.0 / d.firmware.f_sample_Hz, false, where), o.I0);
}

RunOutputs run_robust(const Design& d, const RunOptions& opt) {
  RunOutputs out;
  RunFigures& F = out.fig;
  const auto& g = d.grid.values;
  const size_t np = g.size();
  const double Ts = 1.0 / d.firmware.f_sample_Hz;
  const Motor& m = d.motor;
  std::vector<RobustPoint> pts(np);
  std::vector<Controller> ctl(np);
  TableSpec& t = out.table;
  t.design_name = d.name;
  t.design_file_base = base_name(d.file);
  t.family = d.family;
  t.schedule = static_cast<std::uint8_t>(ctl::ScheduleVariable::kOmegaStar_radps);
  t.grid_name = "omega_star_radps";
  t.grid = g;
  t.sample_period_s = Ts;
  t.names = robust_entry_names();
  if (d.adapt.present) {  // the adaptive law's constants: its design resistance and [adapt]
    t.constants.emplace_back("DesignR_ohm", d.robust.design_R_ohm);
    for (const auto& c : d.adapt.constants) t.constants.emplace_back("Adapt_" + c.first, c.second);
  }
  for (size_t k = 0; k < np; ++k) {
    RobustPoint& p = pts[k];
    p.w0 = g[k];
    p.op = op_point(d, g[k]);
    const std::string where = fmtv("grid point omega* = %.6g rad/s", g[k]);
    ctl[k] = design_point(d, p.op, Ts, true, where);
    const Controller& c = ctl[k];
    p.res_filter = c.res_f; p.res_control = c.res_c; p.agree_filter = c.agree_f; p.agree_control = c.agree_c;
    p.it_filter = c.it_f; p.it_control = c.it_c;
    const double Rd = d.robust.design_R_ohm;
    p.rho = rho_with_plant(d, p.op, c, Rd, m.L_H, Ts);
    p.rho_R_minus = rho_with_plant(d, p.op, c, Rd - 0.1 * m.R_ohm, m.L_H, Ts);
    p.rho_R_plus = rho_with_plant(d, p.op, c, Rd + 0.1 * m.R_ohm, m.L_H, Ts);
    p.rho_L_minus = rho_with_plant(d, p.op, c, Rd, 0.9 * m.L_H, Ts);
    p.rho_L_plus = rho_with_plant(d, p.op, c, Rd, 1.1 * m.L_H, Ts);
    load_rejection(d, p.op, c, Rd, m.L_H, Ts, p.load_dc_radps_per_Nm, p.load_5Hz_radps_per_Nm);
    t.rows.push_back(entries_of(c, p.op.I0));
    F.max_residual_rel = std::max({F.max_residual_rel, c.res_f, c.res_c});
    F.max_second_method_diff = std::max({F.max_second_method_diff, c.agree_f, c.agree_c});
    F.rho_delay_max = std::max(F.rho_delay_max, p.rho);
  }
  F.max_residual_rel_scaled = F.max_residual_rel;
  // Midpoints: interpolated table with the exact plant there; and exact solve for the
  // interpolation error.
  const size_t ne = t.names.size();
  std::vector<double> lo(ne, 1e300), hi(ne, -1e300), amax(ne, 0.0), ierr(ne, 0.0);
  for (const auto& row : t.rows)
    for (size_t e = 0; e < ne; ++e) { lo[e] = std::min(lo[e], row[e]); hi[e] = std::max(hi[e], row[e]); amax[e] = std::max(amax[e], std::abs(row[e])); }
  std::vector<double> rho_mid(np > 0 ? np - 1 : 0), mid_err(np > 0 ? np - 1 : 0, 0.0);
  std::vector<std::vector<double>> mid_abs, mid_int;
  std::vector<Controller> mid_ctl;
  size_t worst_mid = 0;
  for (size_t k = 0; k + 1 < np; ++k) {
    const double wm = 0.5 * (g[k] + g[k + 1]);
    const OpPoint om = op_point(d, wm);
    std::vector<double> in(ne);
    for (size_t e = 0; e < ne; ++e) in[e] = 0.5 * (t.rows[k][e] + t.rows[k + 1][e]);
    const Controller ci = from_entries(in);
    rho_mid[k] = rho_with_plant(d, om, ci, d.robust.design_R_ohm, m.L_H, Ts);
    if (rho_mid[k] > rho_mid[worst_mid]) worst_mid = k;
    const Controller cx = design_point(d, om, Ts, false, fmtv("midpoint omega* = %.6g rad/s", wm));
    const std::vector<double> ex = entries_of(cx, om.I0);
    for (size_t e = 0; e < ne; ++e) {
      ierr[e] = std::max(ierr[e], std::abs(in[e] - ex[e]));
      mid_err[k] = std::max(mid_err[k], std::abs(in[e] - ex[e]));  // absolute; normalised below
    }
    mid_abs.push_back(ex);
    mid_int.push_back(in);
    mid_ctl.push_back(ci);
  }
  F.rho_delay_mid_max = rho_mid.empty() ? 0.0 : rho_mid[worst_mid];
  auto range_of = [&](size_t e) { return std::max(hi[e] - lo[e], 1e-6 * amax[e]); };
  size_t worst_interp = 0;
  for (size_t e = 0; e < ne; ++e) {
    if (amax[e] == 0) continue;
    const double r = ierr[e] / range_of(e);
    if (r > F.max_interp_err_of_range) { F.max_interp_err_of_range = r; worst_interp = e; }
  }
  for (size_t e = 0; e < ne; ++e) {
    // Class = matrix name: the name without its two-digit index ("Lk52" -> "Lk"; "I0" stays).
    const std::string& nm = t.names[e];
    const bool indexed = nm.size() > 2 && std::isdigit(static_cast<unsigned char>(nm[nm.size() - 1])) &&
                         std::isdigit(static_cast<unsigned char>(nm[nm.size() - 2]));
    const std::string cls = indexed ? nm.substr(0, nm.size() - 2) : nm;
    if (F.interp_by_class.empty() || F.interp_by_class.back().first != cls) F.interp_by_class.push_back({cls, 0.0});
    if (amax[e] > 0) F.interp_by_class.back().second = std::max(F.interp_by_class.back().second, ierr[e] / range_of(e));
  }
  // Per midpoint: worst entry relative to its range.
  std::vector<double> mid_rel(mid_err.size(), 0.0);
  std::vector<size_t> mid_worst(mid_err.size(), 0);
  double interp_outside_emf = 0;
  for (size_t k = 0; k < mid_rel.size(); ++k) {
    for (size_t e = 0; e < ne; ++e) {
      if (amax[e] == 0) continue;
      const double rel = std::abs(mid_int[k][e] - mid_abs[k][e]) / range_of(e);
      if (rel > mid_rel[k]) { mid_rel[k] = rel; mid_worst[k] = e; }
    }
    const double e0 = d.robust.emf_start_radps;
    const bool onset = (g[k] <= e0 && e0 <= g[k + 1]) || (g[k] <= -e0 && -e0 <= g[k + 1]);
    if (!onset) interp_outside_emf = std::max(interp_outside_emf, mid_rel[k]);
  }
  F.discrete_ok = F.rho_delay_max < 1.0 && F.rho_delay_mid_max < 1.0;
  // ---- Robustness: the closed loop over the declared box, and the largest box along each axis
  // (grid points with their table rows, midpoints with the interpolated rows; real motor with the
  // full back-EMF).
  struct CheckPoint {
    double w0;
    OpPoint op;
    const Controller* c;
  };
  std::vector<CheckPoint> cps;
  for (size_t k = 0; k < np; ++k) {
    cps.push_back({g[k], pts[k].op, &ctl[k]});
    if (k + 1 < np) cps.push_back({0.5 * (g[k] + g[k + 1]), op_point(d, 0.5 * (g[k] + g[k + 1])), &mid_ctl[k]});
  }
  const double R0 = m.R_ohm, Rd = d.robust.design_R_ohm, L0 = m.L_H;
  auto worst_rho = [&](double R, double L, double* w_at) {
    double r = 0;
    for (const CheckPoint& cp : cps) {
      const double x = rho_with_plant(d, cp.op, *cp.c, R, L, Ts);
      if (!(x <= r)) { r = x; if (w_at) *w_at = cp.w0; }  // (a NaN counts as the worst)
    }
    return r;
  };
  // largest stable step along one axis, by bisection between a stable and an unstable end
  auto edge = [&](auto rho_of, double stable, double far) {
    if (rho_of(far) < 1.0) return far;
    double a = stable, b = far;
    for (int it = 0; it < 12; ++it) {
      const double c = 0.5 * (a + b);
      (rho_of(c) < 1.0 ? a : b) = c;
    }
    return a;
  };
  BoxFigures& B = F.box;
  B.present = d.box.present;
  if (F.rho_delay_max < 1.0) {
    B.tol_R_lo = Rd + R0 * edge([&](double x) { return worst_rho(Rd + R0 * x, L0, nullptr); }, 0.0, -1.0);
    B.tol_R_hi = Rd + R0 * edge([&](double x) { return worst_rho(Rd + R0 * x, L0, nullptr); }, 0.0, 3.0);
    B.tol_L_lo = L0 * edge([&](double y) { return worst_rho(Rd, L0 * y, nullptr); }, 1.0, 0.1);
    B.tol_L_hi = L0 * edge([&](double y) { return worst_rho(Rd, L0 * y, nullptr); }, 1.0, 5.0);
  }
  if (d.box.present) {
    // the worst spectral radius (and, stable points only, the load response) over a box lattice
    auto scan = [&](const Box& bx, double& rho_max, double& w_worst, double& R_worst, double& L_worst, bool loads) {
      for (int i = 0; i < kBoxSteps; ++i)
        for (int j = 0; j < kBoxSteps; ++j) {
          const double R = bx.Re_lo + (bx.Re_hi - bx.Re_lo) * i / (kBoxSteps - 1);
          const double L = bx.L_lo + (bx.L_hi - bx.L_lo) * j / (kBoxSteps - 1);
          for (const CheckPoint& cp : cps) {
            const double x = rho_with_plant(d, cp.op, *cp.c, R, L, Ts);
            if (!(x <= rho_max)) { rho_max = x; w_worst = cp.w0; R_worst = R; L_worst = L; }
            if (!loads || !(x < 1.0)) continue;
            double dc = 0, g5 = 0;
            load_rejection(d, cp.op, *cp.c, R, L, Ts, dc, g5);
            if (g5 > B.load5_max) { B.load5_max = g5; B.load5_w = cp.w0; B.load5_R = R; B.load5_L = L; }
            B.loaddc_max = std::max(B.loaddc_max, dc);
          }
        }
    };
    const Box bx = effective_box(d, false);
    scan(bx, B.rho_max, B.w_worst, B.R_worst, B.L_worst, true);
    B.ok = B.rho_max < 1.0;
    B.Re_lo = bx.Re_lo; B.Re_hi = bx.Re_hi; B.L_lo = bx.L_lo; B.L_hi = bx.L_hi;
    if (has_estimators(d)) {
      double w = 0, R = 0, L = 0;
      scan(effective_box(d, true), B.stuck_rho_max, w, R, L, false);
    }
    if (!B.ok) {
      const std::string msg = fmtv("closed loop UNSTABLE in the declared [robustness] box (effective R %.4g..%.4g ohm, "
                                   "L %.4g..%.4g H): spectral radius %.6f at omega* = %.6g rad/s, R = %.4g ohm, L = %.4g H",
                                   bx.Re_lo, bx.Re_hi, bx.L_lo, bx.L_hi, B.rho_max, B.w_worst, B.R_worst, B.L_worst);
      if (d.box.check == "require") throw CheckError(base_name(d.file) + ": " + msg);
      out.warnings.push_back("ROBUSTNESS CHECK FAILED (reported): " + msg);
    }
  }
  const std::string mode = opt.discrete_check.empty() ? d.firmware.discrete_check : opt.discrete_check;
  if (!F.discrete_ok) {
    size_t wk = 0;
    for (size_t k = 0; k < np; ++k) if (pts[k].rho > pts[wk].rho) wk = k;
    out.discrete_failure = fmtv("discrete closed loop (exact ZOH, one-period delay, interpolated table at midpoints) "
                                "UNSTABLE at f_sample = %.6g Hz: spectral radius %.6f at grid point omega* = %.6g rad/s, "
                                "%.6f at midpoint omega* = %.6g rad/s",
                                d.firmware.f_sample_Hz, pts[wk].rho, pts[wk].w0, F.rho_delay_mid_max,
                                rho_mid.empty() ? 0.0 : 0.5 * (g[worst_mid] + g[worst_mid + 1]));
    if (mode == "require") throw CheckError(base_name(d.file) + ": " + out.discrete_failure);
    out.warnings.push_back("DISCRETE CHECK FAILED (reported): " + out.discrete_failure);
  }
  t.flags = F.discrete_ok ? ctl::kGainTableFlagDiscreteLoopStable : 0U;
  out.quant = quantise(t, d.table);
  const Quantised& q = out.quant;
  for (size_t e = 0; e < ne; ++e) F.max_quant_err_over_bound = std::max(F.max_quant_err_over_bound, q.bound[e] > 0 ? q.worst_abs_err[e] / q.bound[e] : 0.0);

  out.header_name = d.name + "_gains.h";
  out.csv_name = d.name + "_gains.csv";
  out.report_name = d.name + "_report.md";
  out.header = write_header(t, q);
  out.csv = write_csv("omega_star_radps", g, t.names, t.rows);

  const RobustController& c = d.robust;
  std::ostringstream r;
  r << "# Gain table report: design `" << d.name << "` (family `robust`)\n\n"
    << "Generated by tools/hinf_gains from `" << base_name(d.file) << "`; motor file `" << base_name(m.file)
    << "` (`" << m.name << "`). Model, frame and weights: tools/hinf_gains/README.md, \"The robust design\".\n\n## Inputs\n\n"
    << "| quantity | value |\n|---|---|\n"
    << fmtv("| R, L, phi, p | %.6g ohm, %.6g H, %.6g Wb, %d |\n| F, J, KT | %.6g N m s, %.6g kg m^2, %.6g N m/A%s |\n",
            m.R_ohm, m.L_H, m.phi_Wb, m.pole_pairs, m.F_Nms, m.J_kgm2, m.KT_NmPerA, m.KT_defaulted ? " (defaulted: 1.5 p phi)" : "")
    << fmtv("| design resistance | %.6g ohm (the firmware compensates (R_hat - design R) i in volts) |\n", c.design_R_ohm)
    << fmtv("| sample rate | %.6g Hz (Ts = %.6g s), one-period computation delay (nu_prev is a state) |\n", d.firmware.f_sample_Hz, Ts)
    << "| grid | omega* (rad/s), " << d.grid.how << fmtv(", [%.6g, %.6g] |\n", g.front(), g.back())
    << fmtv("| process noise W (a, b, x3, delta, d) | %.4g, %.4g, %.4g, %.4g, %.4g (continuous; Van Loan) |\n", c.W_process(0), c.W_process(1), c.W_process(2), c.W_process(3), c.W_process(4))
    << fmtv("| measurement noise | %.4g A rms per axis |\n| state weights | a, b %.4g; x3 %.4g; delta %.4g; delta + x5 %.4g |\n| input weights | r_nu %.4g, r_u3 %.4g |\n",
            c.meas_noise_A, c.q_ab, c.q_x3, c.q_delta, c.q_theta, c.r_nu, c.r_u3)
    << fmtv("| load-acceleration model | d' = -%.4g d |\n| holding current | %.4g A for |omega*| <= %.4g rad/s, raised cosine to %.4g A at %.4g rad/s and above |\n"
            "| back-EMF angle term | 0 below %.4g rad/s, raised cosine to full at %.4g rad/s |\n",
            c.lambda_d_per_s, c.hold_current_A, c.hold_full_radps, c.run_current_A, c.hold_zero_radps, c.emf_start_radps, c.emf_full_radps);
  if (c.gamma > 0) r << fmtv("| gamma | %.4g (the tool solves the large-gamma limit: LQG pair) |\n", c.gamma);
  if (!d.notes.empty()) { r << "\nNotes:\n\n"; for (const auto& n : d.notes) r << "- " << n << "\n"; }
  r << "\n## Table entries\n\nPer grid point: Az (5x5) and Bz (5x3, columns nu_prev_d, nu_prev_q, u3) of the exact ZOH "
       "model of (a, b, x3, delta, d); Lk (5x2) the current-estimator gain z_f = z_p + Lk (y - C z_p); "
       "K (3x8) with U = (nu_d, nu_q, u3) = -K (z_f, nu_prev_d, nu_prev_q, x5); I0 the holding current (A). "
       "Units SI (A, rad/s, rad, rad/s^2, A/s).\n";
  r << "\n## Riccati solutions per grid point\n\nFilter DARE (process noise Qd by Van Loan, states scaled by sqrt(diag Qd)), "
       "control DARE (inputs scaled to R = I), both by the structured doubling algorithm (SDA); second method: Newton-Hewer iteration (Stein equations) "
       "started from the stabilising gain of a different problem (measurement noise or input weights x10), compared on the "
       "gains Lk and K (max |diff| / max |gain|). "
       "rho: closed-loop spectral radius (plant + estimator + controller, one-period delay). Sensitivity: rho with the plant's "
       "R or L off by 10 % (controller nominal). Load: speed error per N m of load torque, DC and at 5 Hz.\n\n"
    << "| omega* | I0 | res filter | res control | 2nd Lk | 2nd K | rho | rho R-10% | rho R+10% | rho L-10% | rho L+10% | load DC (rad/s/Nm) | load 5 Hz (rad/s/Nm) |\n"
    << "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  double sens_max = 0;
  for (const auto& p : pts) {
    r << fmtv("| %.4g | %.3g | %.1e | %.1e | %.1e | %.1e | %.6f | %.6f | %.6f | %.6f | %.6f | %.4g | %.4g |\n", p.w0, p.op.I0, p.res_filter,
              p.res_control, p.agree_filter, p.agree_control, p.rho, p.rho_R_minus, p.rho_R_plus, p.rho_L_minus, p.rho_L_plus,
              p.load_dc_radps_per_Nm, p.load_5Hz_radps_per_Nm);
    sens_max = std::max({sens_max, p.rho_R_minus, p.rho_R_plus, p.rho_L_minus, p.rho_L_plus});
  }
  double load5 = 0;
  for (const auto& p : pts) load5 = std::max(load5, p.load_5Hz_radps_per_Nm);
  F.sens_rho_max = sens_max;
  F.load_5Hz_max_radps_per_Nm = load5;
  F.interp_err_outside_emf_onset = interp_outside_emf;
  r << fmtv("\nSummary: max DARE residual %.2e; max second-method difference %.2e; rho max %.6f at grid points, %.6f at midpoints "
            "(interpolated table); with R or L off by 10 %%: max %.6f%s. Load (32) (15e-3 N m at 5 Hz) gives at most %.4g rad/s "
            "(%.4g rpm) speed-error amplitude in the frozen linear loop.\n",
            F.max_residual_rel, F.max_second_method_diff, F.rho_delay_max, F.rho_delay_mid_max, sens_max,
            sens_max < 1 ? " (stable)" : " (UNSTABLE for some perturbation)", 15e-3 * load5, 15e-3 * load5 * 60 / (2 * M_PI));
  r << "\nResult: " << (F.discrete_ok ? "**stable** at every grid point and midpoint." : "**FAILED**: " + out.discrete_failure + ".") << "\n";
  {
    const BoxFigures& B = F.box;
    r << "\n## Robustness\n\nSampled closed loop of the real motor (full back-EMF at every speed, one-period delay) with the "
         "table, at every grid point and midpoint (interpolated rows). The resistance is the one the table sees: "
         "R_design + R - R_hat (the firmware compensates (R_hat - R_design) i in volts; without an estimator R_hat = R_nominal); "
         "the law's inductance is the motor file's, the plant's is varied.\n\n";
    r << fmtv("Largest range tolerated along each axis (the other nominal): effective R %.4g .. %.4g ohm (%.3g .. %.3g x the nominal R); "
              "L %.4g .. %.4g H (x %.3g .. %.3g).\n",
              B.tol_R_lo, B.tol_R_hi, B.tol_R_lo / m.R_ohm, B.tol_R_hi / m.R_ohm, B.tol_L_lo, B.tol_L_hi, B.tol_L_lo / m.L_H, B.tol_L_hi / m.L_H);
    if (B.present) {
      r << fmtv("\nDeclared box ([robustness], check `%s`): plant R x %.3g .. %.3g, L x %.3g .. %.3g", d.box.check.c_str(),
                d.box.R_lo, d.box.R_hi, d.box.L_lo, d.box.L_hi);
      if (d.box.R_hat_error > 0) r << fmtv("; resistance estimate within %.3g of the nominal R", d.box.R_hat_error);
      if (d.box.Lb_hi > 0) r << fmtv("; the law's inductance within %.3g .. %.3g of the plant's", d.box.Lb_lo, d.box.Lb_hi);
      r << fmtv(". The table sees effective R %.4g .. %.4g ohm, L %.4g .. %.4g H (plant over the law's nominal); %d x %d lattice.\n\n",
                B.Re_lo, B.Re_hi, B.L_lo, B.L_hi, kBoxSteps, kBoxSteps)
        << fmtv("Largest spectral radius in the box: %.6f at omega* = %.6g rad/s, R = %.4g ohm, L = %.4g H: %s.\n\n", B.rho_max,
                B.w_worst, B.R_worst, B.L_worst, B.ok ? "**stable**" : "**UNSTABLE**")
        << fmtv("Load response across the box: load (32) (15e-3 N m at 5 Hz) gives at most %.4g rpm speed-error amplitude "
                "(omega* = %.6g rad/s, R = %.4g ohm, L = %.4g H); DC: at most %.4g rpm per 10 mN m.\n",
                15e-3 * B.load5_max * 60 / (2 * M_PI), B.load5_w, B.load5_R, B.load5_L, 1e-2 * B.loaddc_max * 60 / (2 * M_PI));
      if (has_estimators(d)) {
        const Box sb = effective_box(d, true);
        r << fmtv("\nA stuck estimate (R_hat and the law's L nominal, plant over the box: effective R %.4g .. %.4g ohm, L %.4g .. "
                  "%.4g H; reported, not required): largest spectral radius %.6f (%s).\n",
                  sb.Re_lo, sb.Re_hi, sb.L_lo, sb.L_hi, B.stuck_rho_max, B.stuck_rho_max < 1.0 ? "stable" : "UNSTABLE");
      }
    } else {
      r << "\nNo [robustness] box declared.\n";
    }
  }
  r << "\n## Interpolation at grid midpoints\n\n"
    << fmtv("Linear interpolation vs an exact solve at each midpoint: max error %.2e of the entry's range (worst entry %s; an "
            "entry constant to round-off is judged against 1e-6 of its magnitude).\n\n", F.max_interp_err_of_range, t.names[worst_interp].c_str())
    << fmtv("Excluding the grid intervals that contain the back-EMF onset (|omega*| = %.4g rad/s, where the estimator gains "
            "for delta and d change within about 1 rad/s): max %.2e of range.\n\n", d.robust.emf_start_radps, interp_outside_emf)
    << d.grid.refine_summary << "\n"
    << "| entry | range | max abs error | error / range |\n|---|---|---|---|\n";
  for (size_t e = 0; e < ne; ++e)
    r << fmtv("| %s | %.4g | %.3e | %.2e |\n", t.names[e].c_str(), hi[e] - lo[e], ierr[e], amax[e] > 0 ? ierr[e] / range_of(e) : 0.0);
  r << "\nWorst midpoint error per entry class (error / range):\n\n| class | max error / range |\n|---|---|\n";
  for (const auto& [cls, v] : F.interp_by_class) r << fmtv("| %s | %.2e |\n", cls.c_str(), v);
  r << "\nPer midpoint (worst entry, error / range; spectral radius with the interpolated table):\n\n"
       "| midpoint omega* | worst entry | error / range | rho (interpolated) |\n|---|---|---|---|\n";
  for (size_t k = 0; k < mid_rel.size(); ++k)
    r << fmtv("| %.5g | %s | %.2e | %.6f |\n", 0.5 * (g[k] + g[k + 1]), t.names[mid_worst[k]].c_str(), mid_rel[k], rho_mid[k]);
  r << "\n## Quantisation\n\nvalue = mantissa * 2^-shift, one shift per entry (shared by all grid points), "
    << fmtv("|mantissa| <= 2^%d. Bound = 2^-shift / 2.\n\n", d.table.mantissa_bits - 1 - d.table.headroom_bits)
    << "| entry | max abs | shift | worst abs error | bound | worst rel. to max abs |\n|---|---|---|---|---|---|\n";
  for (size_t e = 0; e < ne; ++e)
    r << fmtv("| %s | %.4g | %d | %.3e | %.3e | %.2e |%s\n", t.names[e].c_str(), q.max_abs[e], int(q.shift[e]), q.worst_abs_err[e], q.bound[e],
              q.max_abs[e] > 0 ? q.worst_abs_err[e] / q.max_abs[e] : 0.0, q.shift_clamped[e] ? " shift clamped" : "");
  r << fmtv("\nFormat version %u. Grid: shift %d, worst error %.3e. Sample period %u ns. Flags 0x%X. CRC-32 (IEEE 802.3) 0x%08X.\n",
            ctl::kGainTableFormatVersion, int(q.grid_shift), q.grid_worst_err, q.sample_period_ns, t.flags, q.crc32);
  (void)kStateName;
  out.report = r.str();
  return out;
}

}  // namespace hinf::gains
