// Double-precision reference of the robust law family (host only; the golden model of the
// fixed-point port). SI units throughout; the frame is the law's own (angle theta_hat).
//
// One PWM period (the same order as control/law.h: step before the compare values are written,
// commit after them):
//   step(k):   y = (i_d - I0, i_q - i*) in the frame theta_hat_k
//              r = y - C z_p ; z_f = z_p + Lk r ; U = (nu_d, nu_q, u3) = -K [z_f; nu_prev; x5]
//              v = v_ff(R_d, L_d) + L_d nu + (R_hat - R_d) i_hat  (+ the current limit, see below)
//   commit(k): nu_prev <- (v_applied - v_ff - (R_hat - R_d) i_hat) / L_d (what was applied)
//              z_p <- Az z_f + Bz [nu_prev_old; u3] ; x5 += Ts u3 ; theta_hat += Ts (p w_g + u3)
//              estimators (R_hat), governor.
// The table (Az, Bz, Lk, K, I0 per grid point in omega*, the tool's CSV) is designed for the
// resistance R_d of its design file ([controller] design_R_ohm) and the motor's L.
#pragma once

#include <array>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

namespace hinf::ref {

// The tool's CSV (first column the grid, then one column per entry name), interpolated linearly.
class Table {
 public:
  // Throws std::runtime_error naming the file and line.
  void load(const std::string& csv_path);
  bool has(const std::string& name) const { return col_.count(name) != 0; }
  int col(const std::string& name) const;  // throws if missing
  // Linear interpolation at x (held at the ends) into out (one value per column).
  void interp(double x, std::vector<double>& out) const;
  std::size_t columns() const { return names_.size(); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::vector<std::string> names_;
  std::map<std::string, int> col_;
  std::vector<double> grid_;
  std::vector<std::vector<double>> rows_;
};

struct Motor {
  double R_ohm, L_H, phi_Wb, J_kgm2, F_Nms, KT_NmPerA;
  int p;
};

// Design options (HINF_REF_OPTS="key=value,..."; every key, its default and meaning in
// ref_law.cpp, parse_options).
struct Options {
  double R_d = 1.29;        // table's design resistance (ohm; robust_adapt.toml design_R_ohm); < 0: the motor's R
  double L_d = -1;          // table's design inductance (H; v = v_ff + L_d nu); < 0: the motor's L
  int r_est = 3;            // 0: none, 1: EMF magnitude (Gauss-Newton), 2: EMF consistency along the
                            // observer's angle (normalised LMS), 3: correlation with a d-current
                            // injection (r_inj_A at r_inj_hz), see ref_law.cpp
  double r_tau_s = 0.1;     // R estimator: time constant of a full-information update
  double r_filt_s = 1e-4;   // R estimator: low-pass of the EMF and current (first order)
  double r_w_min = 0.0;     // R estimator: frozen below this frame speed (rad/s, electrical)
  double r_lambda = 0.0025; // R estimator: regularisation of the normalisation (A^2)
  double r_inj_A = 0.05;    // d-current injection for the R estimator (amplitude, A; 0 none) ...
  double r_inj_hz = 200;    // ... at this frequency (sine); r_est 3 correlates the d voltage residual with it
  int r_speed = 1;          // R estimator's EMF magnitude: 0 the frame speed, 1 the observer's rotor
                            // speed p (w_law + x3_hat)
  double r_min = 0.5, r_max = 2.5;  // clamps, multiples of the nominal R
  double r_margin = 0;      // left out of the resistive compensation (multiple of the nominal R): the
                            // table sees R_d + r_margin R + R - R_hat
  double i_lim_A = 1.6;     // current limit inside the law (0: none; the board's i_max_A)
  int governor = 1;         // 1: reference governor while current/voltage limited
  double gov_tau_s = 0.005; // governor: time constant toward the estimated speed
  double gov_acc = 5000;    // governor: largest return acceleration to omega* (rad/s^2)
  double gov_u3 = 300;      // while limited: u3 = p x3 + gov_u3 delta (1/s; 0: the LQR's u3)
  int l_est = 1;            // 1: inductance estimator (NLMS on the current innovation)
  double l_tau_s = 0.04;    // its time constant with full excitation
  double l_eps = 2e-4;      // regularisation of the normalisation (A, the regressor's noise floor)
  double l_min = 0.33, l_max = 3.0;  // clamps, multiples of the nominal L
  int l_reg = 2;            // regressor: 0 the whole 1/L part of the predicted change, 1 the command's
                            // part, 2 a d-axis dither (l_dither_A per period, pseudo-random signs)
  double l_dither_A = 4e-3;
  double l_start_s = 0.05, l_tau_start_s = 0.005;  // the first l_start_s of RUN with this time constant
  double id_s = 0, id_gain = 0.3;  // start-up identification: duration, current-loop gain scale
  int l_track = 2;          // 1: first-order tracking of 1/L, 2: second order (with the rate)
  double r_init = 1.0;      // R_hat at the start, multiple of the nominal R
  double start_id_s = 0.1;  // > 0: start-up identification of R and L for this long (standstill)
  int id_shadow = 1;        // 1: the observer runs during the identification, fed what the
                            // identification's current loop applied, and keeps its state at the handover
  double l_init = 1.0;      // L_hat at the start, multiple of the nominal L
  double l_margin = 0.97;   // the law's L_ctrl = l_margin L_hat (< 1: the table sees a slower plant)
  int w_est = 0;            // measurement offset estimate (for the dead-time compensation's current):
                            // 0 none, 1 from the innovation near each phase current's zero (2: also
                            // subtracted from the measurement), 3 from the voltage residual's excess
                            // over each zero (offset_detect); see ref_law.cpp
  double w_gain = 0.3;      // its gain (1: per period, A per A of innovation; 3: per zero)
  double w_band_A = 0.02;   // the zone around a phase current's zero
  double w_emax_A = 0.02;   // clip of one update's input (A)
  double w_max_A = 0.05;    // clamp of |w_hat| (A)
  int w_slope = 0;          // gain scaling: 1 by the phase current's slope at a zero; 3 only: 2 a fixed
                            // 31 A/s in place of the measured slope
  int verbose = 0;
};
Options parse_options(const char* text);  // throws std::runtime_error naming the key
Options today_options();                   // today's `robust` law (HINF_REF_OPTS=preset=today)

struct StepIn {
  double i_d, i_q;             // measured, frame theta_hat (A)
  double w_ref, dw_ref, d2w_ref;  // omega* and derivatives (rad/s mechanical)
  double i_ref, di_ref;        // i* and di*/dt of the app (A, A/s), from the profile
  double w_sched;              // omega* the main loop scheduled the gains at (rad/s)
  double v_max;                // voltage-vector limit (V)
};
struct StepOut {
  double v_d, v_q;             // requested voltage, frame theta_hat (V)
  double theta;                // frame angle at the sample (rad, electrical)
  double w_frame;              // frame speed p w_g + u3 (rad/s electrical)
  double i_dt_d, i_dt_q;       // current for the dead-time compensation: the predicted mean of the
                               // interval the voltage acts over, offset-free (frame theta_hat)
};

class RefLaw {
 public:
  void configure(const Motor& m, double Ts, const Table* t, const Options& o);
  void reset();
  StepOut step(const StepIn& in);
  void commit(double v_app_d, double v_app_q, bool limited);
  double theta() const { return theta_; }
  bool identifying() const { return n_ < id_n_; }
  // Internal signals every `decimation` periods into a CSV (HINF_REF_TRACE), for the design notes.
  void trace_to(std::FILE* f, int decimation) { trace_ = f; trace_dec_ = decimation; }
  double R_hat() const { return R_hat_; }
  double w_hat_d() const { return w_d_; }
  double w_hat_q() const { return w_q_; }

 private:
  Motor m_{};
  double Ts_ = 0;
  const Table* t_ = nullptr;
  Options o_{};
  double R_d_ = 0, L_d_ = 0;
  // table columns
  int cAz_ = 0, cBz_ = 0, cLk_ = 0, cK_ = 0, cI0_ = 0;
  std::vector<double> g_;  // interpolated entries of this period
  // state
  std::array<double, 5> zp_{}, zf_{};
  double nu_d_ = 0, nu_q_ = 0, x5_ = 0, theta_ = 0;
  double u3_ = 0, w_frame_ = 0, we_g_ = 0;
  double vff_d_ = 0, vff_q_ = 0, vr_d_ = 0, vr_q_ = 0;  // feedforward, resistive compensation
  double M_[4] = {0, 0, 0, 0};                         // v = v_ff + vr + M nu (row-major)
  double I0_ = 0, i_ref_ = 0;
  double i_meas_d_ = 0, i_meas_q_ = 0;
  bool clipped_ = false;
  // governor: the law's own reference (rad/s mechanical) and its derivative
  double w_g_ = 0, dw_g_ = 0;
  bool gov_on_ = false;
  // L estimator: gam = L_d / L_hat, the regressor of the last prediction
  double gam_ = 1, gc_prev_ = 1, gdot_ = 0, phi_d_ = 0, phi_q_ = 0;
  double dith_ = 0;  // nu of the dither computed last step (applied during this interval), then now
  unsigned lfsr_ = 0x2545F491U;
  // R estimator
  double R_hat_ = 0;
  double inj_ph_ = 0, inj_now_ = 0, inj_prev_ = 0, h_f_ = 0;  // injection phase (rad), its value at k, k-1, filtered
  double e_d_f_ = 0, e_q_f_ = 0, i_d_f_ = 0, i_q_f_ = 0, w_f_ = 0, w_r_f_ = 0, w_rot_prev_ = 0;
  double v_prev_d_ = 0, v_prev_q_ = 0, v_prev2_d_ = 0, v_prev2_q_ = 0;  // applied voltages k-1, k-2
  double i_prev_d_ = 0, i_prev_q_ = 0, w_frame_prev_ = 0;
  double w_ref_in_ = 0;
  bool have_prev_ = false;
  long n_ = 0;
  // start-up identification
  StepOut ident_step(const StepIn& in);
  void ident_commit(double v_app_d, double v_app_q);
  long id_n_ = 0, id_done_n_ = 0;
  double id_ed_ = 0, id_eq_ = 0, id_xd_ = 0, id_xq_ = 0, id_sxy_ = 0, id_sxx_ = 0, id_sv_ = 0, id_si_ = 0;
  double id_dith_[2] = {0, 0};
  // measurement offset estimate (law frame) and the phase currents the dead-time compensation
  // assumed for the last two intervals ([0]: computed this step, [1]: last step)
  double w_d_ = 0, w_q_ = 0;
  double cph_[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  double wz_s_[3] = {0, 0, 0}, wz_bg_[3] = {0, 0, 0};  // offset detector (w_est 3): zone sum, background
  bool wz_in_[3] = {false, false, false};

  void offset_detect(double ed, double eq, double i_mag, double w_frame);
  std::FILE* trace_ = nullptr;
  int trace_dec_ = 20;
  long trace_n_ = 0;
};

}  // namespace hinf::ref
