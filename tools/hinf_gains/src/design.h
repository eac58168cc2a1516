// Design files (TOML): reading, validation, the in-memory design.
#pragma once

#include <Eigen/Dense>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "config/motor.h"
#include "config/reader.h"

namespace hinf::gains {

// Bad input: the message names the file, the line and the key or condition (the design schema
// and the motor loader of tools/config, the same messages as every other reader).
using InputError = hinf::config::ConfigError;
// A design check failed (no stabilising solution, a Hurwitz/Schur test, grid coverage, ...).
struct CheckError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

using Motor = hinf::config::Motor;  // config/motors/*.toml

// Piecewise-linear reference profile omega*(t): breakpoints t_s and values in `unit`.
struct Reference {
  bool present = false;
  std::string unit = "rad/s";  // "rpm" or "rad/s"
  double to_radps = 1.0;
  std::vector<double> t_s, omega;  // omega in `unit`
  double omega_radps(double t) const;
  double domega_radps2(double t) const;  // right derivative (piecewise constant)
  double t_end() const { return t_s.empty() ? 0.0 : t_s.back(); }
};

struct Grid {
  std::string variable;  // "i_star_A" (paper) or "omega_star_radps" (robust)
  std::vector<double> values;  // the grid the table uses (after refinement, see refine.h)
  std::string how;  // human-readable description for the report
  // Adaptive refinement (refine.h): every interval whose midpoint interpolation error exceeds
  // interp_budget (fraction of each judged entry's range over the grid) is bisected, until all
  // midpoints are within budget; more than max_points points is a CheckError.
  double interp_budget = 1e-3;  // [grid] interp_budget
  int max_points = 512;         // [grid] max_points (<= kGainTableMaxPoints)
  std::vector<double> base;     // the grid as the design file gives it (before refinement)
  // Filled by the refinement (for the report).
  bool refined = false;
  int refine_passes = 0;
  std::string refine_summary;  // markdown lines: where points were inserted, final spacing
};

struct PaperController {
  double gamma = 0, epsilon = 0, kd_radps = 0, kq_radps = 0;
  Eigen::Vector3d rho = Eigen::Vector3d::Ones();  // weight per state (rho in (24))
};

struct RobustController {
  double gamma = 0;          // 0 = the large-gamma (LQG/H2) limit
  double lambda_d_per_s = 1.0;
  Eigen::VectorXd W_process;  // 5 diagonal entries (a, b, x3, delta, d) continuous intensities
  double meas_noise_A = 1e-3;
  double q_ab = 1, q_x3 = 1e-2, q_delta = 1, q_theta = 1;
  double r_nu = 1e-9, r_u3 = 1e-6;
  double hold_current_A = 1.0, hold_full_radps = 20.0, hold_zero_radps = 45.0;
  double run_current_A = 0.0;  // I0 floor at every speed (optional key; 0 = none)
  double emf_start_radps = 8.0, emf_full_radps = 20.0;
  // Resistance of the design model (optional key design_R_ohm; default the motor's R). The firmware
  // compensates the difference to its running estimate R_hat in volts, (R_hat - design_R) i, so
  // the table sees a plant with the design resistance whatever the motor's.
  double design_R_ohm = 0.0;
};

struct Firmware {
  double f_sample_Hz = 0;
  int delay_periods = 1;
  std::string discrete_check = "require";  // "require" or "report"
};

struct TableFormat {
  int mantissa_bits = 32;  // total bits of the mantissa (sign included), <= 32
  int headroom_bits = 1;
};

// Declared uncertainty box ([robustness], optional): the tool checks the sampled closed loop with
// the plant anywhere in it (grid points and midpoints) and reports the largest box it tolerates.
// R_scale, L_scale: the plant's R and L as multiples of the motor file's. A design whose firmware
// tracks them declares the error band its estimates leave: R_hat_error (|R_hat - R| / R_nominal;
// the table then sees R_design + R - R_hat) and L_hat_band (the law's inductance over the plant's,
// L_ctrl / L); the check then covers that band for every plant in the box, and a stuck estimate
// (R_hat, L_ctrl nominal over the box) is reported, not required.
struct Robustness {
  bool present = false;
  double R_lo = 1, R_hi = 1, L_lo = 1, L_hi = 1;
  double R_hat_error = 0;        // 0: no resistance estimate (R_hat = R_nominal)
  double Lb_lo = 0, Lb_hi = 0;   // L_hat_band; 0, 0: no inductance estimate (L_ctrl = L_nominal)
  std::string check = "report";  // "require": a design that fails its box is refused
};

// [adapt]: the adaptive law's tuning constants (name, value; config/README.md "Design files"),
// passed through into the generated header for the firmware law's compile-time builders.
struct Adapt {
  bool present = false;
  std::vector<std::pair<std::string, double>> constants;
};

struct Design {
  std::string file, name, family;  // family: "paper" or "robust"
  Motor motor;
  Reference reference;
  Grid grid;
  PaperController paper;
  RobustController robust;
  Firmware firmware;
  TableFormat table;
  Robustness box;
  Adapt adapt;
  std::vector<std::string> notes;  // things the tool defaulted or derived, for the report
};

// Reads a design file and the motor file it names (path relative to the design file, or
// `motor_override` when not empty). Throws InputError on any bad input.
Design load_design(const std::string& path, const std::string& motor_override = "");

// i*(t) of (21) for the motor and reference: (F w* + J dw*/dt) / KT.
double i_star_of(const Motor& m, double omega_radps, double domega_radps2);

}  // namespace hinf::gains
