// Design files against the design schema of tools/config; the checks between keys (grid
// modes, the grid covering the reference, tapers in order) are here.
#include "design.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "config/schemas.h"
#include "control/gain_table.h"

namespace hinf::gains {
namespace fs = std::filesystem;

using hinf::config::fmt;
using hinf::config::Table;

namespace {

// A key the chosen alternative needs (the schema cannot know which alternative a file takes).
void need(const Table& t, const std::string& key, const std::string& why) {
  if (!t.has(key)) t.fail(key, "missing (required " + why + ")");
}
void only(const Table& t, const std::string& key, const std::string& why) {
  if (t.has(key)) t.fail(key, "only " + why);
}

}  // namespace

double Reference::omega_radps(double t) const {
  if (t_s.empty()) return 0.0;
  if (t <= t_s.front()) return omega.front() * to_radps;
  if (t >= t_s.back()) return omega.back() * to_radps;
  const auto it = std::upper_bound(t_s.begin(), t_s.end(), t);
  const size_t k = static_cast<size_t>(it - t_s.begin()) - 1;
  const double f = (t - t_s[k]) / (t_s[k + 1] - t_s[k]);
  return (omega[k] + f * (omega[k + 1] - omega[k])) * to_radps;
}

double Reference::domega_radps2(double t) const {
  if (t_s.size() < 2 || t < t_s.front() || t >= t_s.back()) return 0.0;
  const auto it = std::upper_bound(t_s.begin(), t_s.end(), t);
  const size_t k = static_cast<size_t>(it - t_s.begin()) - 1;
  return (omega[k + 1] - omega[k]) / (t_s[k + 1] - t_s[k]) * to_radps;
}

double i_star_of(const Motor& m, double w, double dw) {
  return (m.F_Nms * w + m.J_kgm2 * dw) / m.KT_NmPerA;
}

Design load_design(const std::string& path, const std::string& motor_override) {
  Design d;
  d.file = path;
  const hinf::config::Document doc(path, hinf::config::design_schema());

  const Table sd = doc.table("design");
  d.name = sd.text("name");
  if (d.name.empty() || d.name.size() > 31 ||
      !std::all_of(d.name.begin(), d.name.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; })) {
    sd.fail("name", "must be 1..31 characters [A-Za-z0-9_] (got '" + d.name + "')");
  }
  d.family = sd.text("family");
  std::string motor_path = sd.path("motor");
  if (!motor_override.empty()) {
    motor_path = motor_override;
    d.notes.push_back("motor file overridden on the command line: " + fs::path(motor_override).filename().string());
  }
  d.motor = hinf::config::load_motor(motor_path);
  if (d.motor.KT_defaulted) {
    d.notes.push_back("KT_NmPerA not given in " + fs::path(motor_path).filename().string() + ": defaulted to " +
                      hinf::config::kKtDefault + " = " + fmt(d.motor.KT_NmPerA) + " N m/A");
  }

  // Reference profile (optional for robust, required when the grid is derived from it).
  const Table sr = doc.table("reference");
  if (sr.present()) {
    d.reference.present = true;
    d.reference.unit = sr.text("unit");
    d.reference.to_radps = d.reference.unit == "rpm" ? 2.0 * M_PI / 60.0 : 1.0;
    d.reference.t_s = sr.numbers("t_s");
    d.reference.omega = sr.numbers("omega");
    if (d.reference.t_s.size() < 2) sr.fail("t_s", "needs at least 2 breakpoints");
    if (d.reference.t_s.size() != d.reference.omega.size()) {
      sr.fail("omega", "must have as many values as t_s (" + std::to_string(d.reference.t_s.size()) + ")");
    }
    for (size_t k = 1; k < d.reference.t_s.size(); ++k) {
      if (!(d.reference.t_s[k] > d.reference.t_s[k - 1])) {
        sr.fail("t_s", "breakpoints must be strictly increasing (element " + std::to_string(k + 1) + ")");
      }
    }
  }

  // Firmware loop.
  const Table sf = doc.table("firmware");
  d.firmware.f_sample_Hz = sf.number("f_sample_Hz");
  d.firmware.delay_periods = static_cast<int>(sf.integer("computation_delay_periods"));
  d.firmware.discrete_check = sf.text("discrete_check");

  const Table st = doc.table("table");
  d.table.mantissa_bits = static_cast<int>(st.integer("mantissa_bits"));
  d.table.headroom_bits = static_cast<int>(st.integer("headroom_bits"));

  // Controller (its keys depend on the family).
  const Table sc = doc.table("controller", d.family);
  if (d.family == "paper") {
    d.paper.gamma = sc.number("gamma");
    d.paper.epsilon = sc.number("epsilon");
    d.paper.kd_radps = sc.number("kd_radps");
    d.paper.kq_radps = sc.number("kq_radps");
    if (sc.has("rho") == sc.has("rho_weights")) {
      sc.fail_table("needs exactly one of 'rho' (one weight for every state) or 'rho_weights' (one per state)");
    }
    if (sc.has("rho")) {
      d.paper.rho = Eigen::Vector3d::Constant(sc.number("rho"));
    } else {
      const auto w = sc.numbers("rho_weights");
      if (w.size() != 3) sc.fail("rho_weights", "needs 3 values (id, iq - i*, w - w*), got " + std::to_string(w.size()));
      d.paper.rho = Eigen::Vector3d(w[0], w[1], w[2]);
    }
  } else {
    RobustController& r = d.robust;
    r.gamma = sc.number("gamma");
    r.lambda_d_per_s = sc.number("lambda_d_per_s");
    const auto w = sc.numbers("W_process");
    if (w.size() != 5) sc.fail("W_process", "needs 5 values (a, b, x3, delta, d), got " + std::to_string(w.size()));
    r.W_process = Eigen::Map<const Eigen::VectorXd>(w.data(), 5);
    r.meas_noise_A = sc.number("meas_noise_A");
    r.q_ab = sc.number("q_ab");
    r.q_x3 = sc.number("q_x3");
    r.q_delta = sc.number("q_delta");
    r.q_theta = sc.number("q_theta");
    r.r_nu = sc.number("r_nu");
    r.r_u3 = sc.number("r_u3");
    r.hold_current_A = sc.number("hold_current_A");
    r.hold_full_radps = sc.number("hold_full_radps");
    r.hold_zero_radps = sc.number("hold_zero_radps");
    if (!(r.hold_zero_radps > r.hold_full_radps)) sc.fail("hold_zero_radps", "must be > hold_full_radps (" + fmt(r.hold_full_radps) + ")");
    r.run_current_A = sc.number("run_current_A");
    if (!(r.run_current_A <= r.hold_current_A)) sc.fail("run_current_A", "must be <= hold_current_A (" + fmt(r.hold_current_A) + ")");
    r.design_R_ohm = sc.has("design_R_ohm") ? sc.number("design_R_ohm") : d.motor.R_ohm;
    r.emf_start_radps = sc.number("emf_start_radps");
    r.emf_full_radps = sc.number("emf_full_radps");
    if (!(r.emf_full_radps > r.emf_start_radps)) sc.fail("emf_full_radps", "must be > emf_start_radps (" + fmt(r.emf_start_radps) + ")");
  }

  // The adaptive law's tuning (robust family), every key with its default.
  const Table sa = doc.table("adapt");
  if (sa.present()) {
    if (d.family != "robust") sa.fail_table("is implemented for family 'robust' only");
    d.adapt.present = true;
    for (const char* k : {"r_inj_A", "r_inj_Hz", "r_tau_s", "r_filt_s", "r_min", "r_max", "l_tau_s", "l_start_s", "l_tau_start_s", "l_dither_A", "l_min", "l_max", "l_margin", "start_id_s", "i_lim_A", "gov_tau_s", "gov_acc_radps2", "gov_u3_per_s",
                          "dt_offset_band_A", "dt_offset_gain", "dt_offset_max_A", "dt_offset_min_radps", "dt_offset_leak_s"})
      d.adapt.constants.emplace_back(k, sa.number(k));
    // the holding current after the first run (0: hold_current_A), with the taper it scales
    const RobustController& r = d.robust;
    const double stop_A = sa.number("stop_hold_A");
    if (stop_A != 0.0 && !(stop_A >= r.hold_current_A)) sa.fail("stop_hold_A", "must be 0 or >= hold_current_A (" + fmt(r.hold_current_A) + ")");
    d.adapt.constants.emplace_back("stop_hold_A", stop_A == 0.0 ? r.hold_current_A : stop_A);
    d.adapt.constants.emplace_back("hold_current_A", r.hold_current_A);
    d.adapt.constants.emplace_back("run_current_A", r.run_current_A);
    d.adapt.constants.emplace_back("hold_zero_radps", r.hold_zero_radps);
  }

  // Declared uncertainty box (robust family).
  const Table sb = doc.table("robustness");
  if (sb.present()) {
    if (d.family != "robust") sb.fail_table("is implemented for family 'robust' only");
    Robustness& b = d.box;
    b.present = true;
    auto range = [&](const char* key, double& lo, double& hi) {
      const auto v = sb.numbers(key);
      if (v.size() != 2) sb.fail(key, "needs 2 values [low, high], got " + std::to_string(v.size()));
      if (!(v[0] <= 1 && v[1] >= 1)) sb.fail(key, "needs low <= 1 <= high");
      lo = v[0];
      hi = v[1];
    };
    range("R_scale", b.R_lo, b.R_hi);
    range("L_scale", b.L_lo, b.L_hi);
    b.R_hat_error = sb.number("R_hat_error");
    if (sb.has("L_hat_band")) range("L_hat_band", b.Lb_lo, b.Lb_hi);
    b.check = sb.text("check");
  }

  // Scheduling grid: one of three ways to give it.
  const Table sg = doc.table("grid");
  d.grid.variable = sg.text("variable");
  const std::string expect = d.family == "paper" ? "i_star_A" : "omega_star_radps";
  if (d.grid.variable != expect) sg.fail("variable", "family '" + d.family + "' is scheduled on '" + expect + "'");
  const bool uniform = sg.has("min") || sg.has("max");
  const bool segments = sg.has("edges") || sg.has("steps");
  const bool from_ref = sg.has("from_reference") || sg.has("margin");
  if (int(uniform) + int(segments) + int(from_ref) != 1) {
    sg.fail_table("needs exactly one way to give the grid: min, max, points (uniform); edges, steps (piecewise "
                  "uniform); or from_reference, margin, points (spanning the reference)");
  }
  std::vector<double>& g = d.grid.values;
  if (uniform || from_ref) {
    need(sg, "points", uniform ? "for a uniform grid" : "with from_reference");
    const long long n = sg.integer("points");
    double lo, hi;
    if (uniform) {
      need(sg, "min", "for a uniform grid: min, max, points");
      need(sg, "max", "for a uniform grid: min, max, points");
      lo = sg.number("min");
      hi = sg.number("max");
      if (!(hi > lo)) sg.fail("max", "must be > grid.min (" + fmt(lo) + ")");
      d.grid.how = "uniform, " + std::to_string(n) + " points";
    } else {
      need(sg, "from_reference", "with margin: from_reference = true");
      need(sg, "margin", "with from_reference");
      if (!sg.boolean("from_reference")) sg.fail("from_reference", "set to true or give min/max");
      if (!d.reference.present) sg.fail("from_reference", "needs a [reference] table");
      const double margin = sg.number("margin");
      lo = 1e300; hi = -1e300;
      for (size_t k = 0; k + 1 < d.reference.t_s.size(); ++k) {
        const double t0 = d.reference.t_s[k], t1 = d.reference.t_s[k + 1];
        const double dw = d.reference.domega_radps2(0.5 * (t0 + t1));
        for (double t : {t0, t1}) {
          const double v = d.grid.variable == "i_star_A"
                               ? i_star_of(d.motor, d.reference.omega_radps(t), dw)
                               : d.reference.omega_radps(t);
          lo = std::min(lo, v); hi = std::max(hi, v);
        }
      }
      const double span = std::max(hi - lo, 1e-12);
      lo -= margin * span; hi += margin * span;
      d.grid.how = "derived from the reference with a margin of " + fmt(margin) +
                   " of the span, " + std::to_string(n) + " points";
    }
    for (long long k = 0; k < n; ++k) g.push_back(lo + (hi - lo) * double(k) / double(n - 1));
  } else {
    need(sg, "edges", "for a piecewise uniform grid: edges, steps");
    need(sg, "steps", "for a piecewise uniform grid: edges, steps");
    only(sg, "points", "for a uniform grid or with from_reference (edges and steps give the points)");
    const auto edges = sg.numbers("edges");
    const auto steps = sg.numbers("steps");
    if (edges.size() < 2) sg.fail("edges", "needs at least 2 values");
    if (steps.size() + 1 != edges.size()) sg.fail("steps", "needs one value per segment (" + std::to_string(edges.size() - 1) + ")");
    g.push_back(edges[0]);
    for (size_t s = 0; s < steps.size(); ++s) {
      const double len = edges[s + 1] - edges[s];
      if (!(len > 0)) sg.fail("edges", "must be strictly increasing");
      const double nseg = std::round(len / steps[s]);
      if (std::abs(nseg * steps[s] - len) > 1e-9 * std::max(1.0, len)) {
        sg.fail("steps", "step " + fmt(steps[s]) + " does not divide segment " + std::to_string(s));
      }
      for (int k = 1; k <= int(nseg); ++k) g.push_back(edges[s] + len * k / nseg);
    }
    if (g.size() > ctl::kGainTableMaxPoints) {
      sg.fail("steps", "more than " + std::to_string(ctl::kGainTableMaxPoints) + " grid points (" + std::to_string(g.size()) + ")");
    }
    d.grid.how = "piecewise uniform, " + std::to_string(g.size()) + " points";
  }
  // Adaptive refinement: budget (fraction of range) and the point cap.
  d.grid.interp_budget = sg.number("interp_budget");
  const long long cap = sg.integer("max_points");
  if (static_cast<size_t>(cap) < g.size()) {
    sg.fail("max_points", "is " + std::to_string(cap) + " but the base grid already has " + std::to_string(g.size()) + " points");
  }
  d.grid.max_points = static_cast<int>(cap);
  d.grid.base = g;

  // The grid must cover the reference (both sides of every corner).
  if (d.reference.present) {
    for (size_t k = 0; k + 1 < d.reference.t_s.size(); ++k) {
      const double t0 = d.reference.t_s[k], t1 = d.reference.t_s[k + 1];
      const double dw = d.reference.domega_radps2(0.5 * (t0 + t1));
      for (double t : {t0, t1}) {
        const double v = d.grid.variable == "i_star_A" ? i_star_of(d.motor, d.reference.omega_radps(t), dw)
                                                       : d.reference.omega_radps(t);
        const double tol = 1e-12 * std::max(1.0, std::abs(v));
        if (v < g.front() - tol || v > g.back() + tol) {
          std::ostringstream o;
          o.precision(6);
          o << "does not cover the reference: " << d.grid.variable << " = " << v << " at t = " << t
            << " s is outside [" << g.front() << ", " << g.back() << "]";
          sg.fail_table(o.str());
        }
      }
    }
  }
  return d;
}

}  // namespace hinf::gains
