#include "design.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#define TOML_EXCEPTIONS 1
#include <toml++/toml.h>

#include "control/gain_table.h"

namespace hinf::gains {
namespace fs = std::filesystem;

namespace {

std::string where(const std::string& file, const toml::source_region& src) {
  std::ostringstream o;
  o << file;
  if (src.begin.line > 0) o << ":" << src.begin.line << ":" << src.begin.column;
  return o.str();
}

// One TOML table being read: remembers the keys used so unknown keys can be reported.
class Section {
 public:
  Section(const std::string& file, const std::string& name, const toml::table* t)
      : file_(file), name_(name), t_(t) {}
  bool present() const { return t_ != nullptr; }
  bool has(const std::string& key) const { return t_ && t_->get(key) != nullptr; }
  std::string key_name(const std::string& key) const { return name_.empty() ? key : name_ + "." + key; }

  const toml::node* node(const std::string& key, bool required) {
    used_.insert(key);
    const toml::node* n = t_ ? t_->get(key) : nullptr;
    if (!n && required) {
      std::string ctx;
      if (!t_) ctx = " (table [" + name_ + "] is missing)";
      else if (!name_.empty()) ctx = " (in table [" + name_ + "] at line " + std::to_string(t_->source().begin.line) + ")";
      throw InputError(file_ + ": missing key '" + key_name(key) + "'" + ctx);
    }
    return n;
  }
  [[noreturn]] void fail(const toml::node* n, const std::string& key, const std::string& what) const {
    throw InputError(where(file_, n ? n->source() : t_->source()) + ": key '" + key_name(key) +
                     "': " + what);
  }
  double num(const std::string& key, bool required = true, double dflt = 0.0) {
    const toml::node* n = node(key, required);
    if (!n) return dflt;
    if (!n->is_number()) fail(n, key, "expected a number");
    const double v = n->value<double>().value();
    if (!std::isfinite(v)) fail(n, key, "value is not finite");
    return v;
  }
  double positive(const std::string& key, bool required = true, double dflt = 0.0) {
    const double v = num(key, required, dflt);
    if (has(key) && !(v > 0.0)) fail(t_->get(key), key, "must be > 0 (got " + fmt(v) + ")");
    return v;
  }
  double nonneg(const std::string& key, bool required = true, double dflt = 0.0) {
    const double v = num(key, required, dflt);
    if (has(key) && !(v >= 0.0)) fail(t_->get(key), key, "must be >= 0 (got " + fmt(v) + ")");
    return v;
  }
  long long integer(const std::string& key, bool required = true, long long dflt = 0) {
    const toml::node* n = node(key, required);
    if (!n) return dflt;
    if (!n->is_integer()) fail(n, key, "expected an integer");
    return n->value<long long>().value();
  }
  bool boolean(const std::string& key, bool required, bool dflt) {
    const toml::node* n = node(key, required);
    if (!n) return dflt;
    if (!n->is_boolean()) fail(n, key, "expected true or false");
    return n->value<bool>().value();
  }
  std::string str(const std::string& key, bool required = true, const std::string& dflt = "") {
    const toml::node* n = node(key, required);
    if (!n) return dflt;
    if (!n->is_string()) fail(n, key, "expected a string");
    return n->value<std::string>().value();
  }
  std::string choice(const std::string& key, const std::vector<std::string>& allowed,
                     bool required = true, const std::string& dflt = "") {
    const std::string v = str(key, required, dflt);
    if (std::find(allowed.begin(), allowed.end(), v) == allowed.end()) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "'" : ", '") + a + "'";
      fail(t_ ? t_->get(key) : nullptr, key, "'" + v + "' is not one of " + list);
    }
    return v;
  }
  std::vector<double> numbers(const std::string& key, bool required = true) {
    const toml::node* n = node(key, required);
    std::vector<double> out;
    if (!n) return out;
    const toml::array* a = n->as_array();
    if (!a) fail(n, key, "expected an array of numbers");
    for (const toml::node& e : *a) {
      if (!e.is_number()) fail(&e, key, "every element must be a number");
      const double v = e.value<double>().value();
      if (!std::isfinite(v)) fail(&e, key, "element is not finite");
      out.push_back(v);
    }
    return out;
  }
  Section sub(const std::string& key, bool required) {
    const toml::node* n = node(key, required);
    if (n && !n->is_table()) fail(n, key, "expected a table [" + key_name(key) + "]");
    return Section(file_, name_.empty() ? key : key_name(key), n ? n->as_table() : nullptr);
  }
  // Every key of the table must have been asked for.
  void finish() const {
    if (!t_) return;
    for (auto&& [k, v] : *t_) {
      const std::string key(k.str());
      if (!used_.count(key)) {
        throw InputError(where(file_, v.source()) + ": unknown key '" +
                         (name_.empty() ? key : key_name(key)) + "'");
      }
    }
  }
  const toml::table* table() const { return t_; }
  static std::string fmt(double v) {
    std::ostringstream o;
    o.precision(6);
    o << v;
    return o.str();
  }

 private:
  std::string file_, name_;
  const toml::table* t_;
  std::set<std::string> used_;
};

toml::table parse(const std::string& path) {
  if (!fs::exists(path)) throw InputError(path + ": file not found");
  try {
    return toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    std::ostringstream o;
    o << path << ":" << e.source().begin.line << ":" << e.source().begin.column
      << ": TOML syntax error: " << e.description();
    throw InputError(o.str());
  }
}

Motor load_motor(const std::string& path, std::vector<std::string>& notes) {
  toml::table root = parse(path);
  Section top(path, "", &root);
  Section s = top.sub("motor", true);
  Motor m;
  m.file = path;
  m.name = s.str("name");
  m.R_ohm = s.positive("R_ohm");
  m.L_H = s.positive("L_H");
  m.phi_Wb = s.positive("phi_Wb");
  const long long p = s.integer("pole_pairs");
  if (p < 1 || p > 100) s.fail(s.table()->get("pole_pairs"), "pole_pairs", "must be 1..100");
  m.pole_pairs = static_cast<int>(p);
  m.F_Nms = s.nonneg("F_Nms");
  m.J_kgm2 = s.positive("J_kgm2");
  if (s.has("KT_NmPerA")) {
    m.KT_NmPerA = s.positive("KT_NmPerA");
  } else {
    s.node("KT_NmPerA", false);
    m.KT_NmPerA = 1.5 * m.pole_pairs * m.phi_Wb;
    m.KT_defaulted = true;
    notes.push_back("KT_NmPerA not given in " + fs::path(path).filename().string() + ": defaulted to 1.5 * pole_pairs * phi_Wb = " +
                    Section::fmt(m.KT_NmPerA) + " N m/A");
  }
  s.finish();
  top.finish();
  return m;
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
  toml::table root = parse(path);
  Section top(path, "", &root);

  Section sd = top.sub("design", true);
  d.name = sd.str("name");
  if (d.name.empty() || d.name.size() > 31 ||
      !std::all_of(d.name.begin(), d.name.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; })) {
    sd.fail(root["design"]["name"].node(), "name", "must be 1..31 characters [A-Za-z0-9_]");
  }
  d.family = sd.choice("family", {"paper", "robust"});
  std::string motor_path = sd.str("motor");
  if (!motor_override.empty()) {
    motor_path = motor_override;
    d.notes.push_back("motor file overridden on the command line: " + fs::path(motor_override).filename().string());
  } else if (fs::path(motor_path).is_relative()) {
    motor_path = (fs::path(path).parent_path() / motor_path).lexically_normal().string();
  }
  sd.finish();
  d.motor = load_motor(motor_path, d.notes);

  // Reference profile (optional for robust, required when the grid is derived from it).
  Section sr = top.sub("reference", false);
  if (sr.present()) {
    d.reference.present = true;
    d.reference.unit = sr.choice("unit", {"rpm", "rad/s"});
    d.reference.to_radps = d.reference.unit == "rpm" ? 2.0 * M_PI / 60.0 : 1.0;
    d.reference.t_s = sr.numbers("t_s");
    d.reference.omega = sr.numbers("omega");
    if (d.reference.t_s.size() < 2) sr.fail(sr.table()->get("t_s"), "t_s", "needs at least 2 breakpoints");
    if (d.reference.t_s.size() != d.reference.omega.size()) {
      sr.fail(sr.table()->get("omega"), "omega", "must have as many values as t_s (" +
              std::to_string(d.reference.t_s.size()) + ")");
    }
    for (size_t k = 1; k < d.reference.t_s.size(); ++k) {
      if (!(d.reference.t_s[k] > d.reference.t_s[k - 1])) {
        sr.fail(sr.table()->get("t_s"), "t_s", "breakpoints must be strictly increasing (index " +
                std::to_string(k) + ")");
      }
    }
    sr.finish();
  }

  // Firmware loop.
  Section sf = top.sub("firmware", true);
  d.firmware.f_sample_Hz = sf.positive("f_sample_Hz");
  const long long delay = sf.integer("computation_delay_periods", false, 1);
  if (delay < 0 || delay > 1) sf.fail(root["firmware"]["computation_delay_periods"].node(), "computation_delay_periods", "must be 0 or 1");
  d.firmware.delay_periods = static_cast<int>(delay);
  d.firmware.discrete_check = sf.choice("discrete_check", {"require", "report"}, false, "require");
  sf.finish();

  Section st = top.sub("table", false);
  if (st.present()) {
    const long long mb = st.integer("mantissa_bits", false, 32);
    if (mb < 8 || mb > 32) st.fail(root["table"]["mantissa_bits"].node(), "mantissa_bits", "must be 8..32");
    const long long hb = st.integer("headroom_bits", false, 1);
    if (hb < 0 || hb > 8) st.fail(root["table"]["headroom_bits"].node(), "headroom_bits", "must be 0..8");
    d.table.mantissa_bits = static_cast<int>(mb);
    d.table.headroom_bits = static_cast<int>(hb);
    st.finish();
  }

  // Controller.
  Section sc = top.sub("controller", true);
  if (d.family == "paper") {
    d.paper.gamma = sc.positive("gamma");
    d.paper.epsilon = sc.nonneg("epsilon");
    d.paper.kd_radps = sc.nonneg("kd_radps");
    d.paper.kq_radps = sc.nonneg("kq_radps");
    const bool has_rho = sc.has("rho"), has_w = sc.has("rho_weights");
    if (has_rho == has_w) {
      throw InputError(path + ": table [controller] needs exactly one of 'controller.rho' "
                       "(scalar) or 'controller.rho_weights' (one per state)");
    }
    if (has_rho) {
      d.paper.rho = Eigen::Vector3d::Constant(sc.positive("rho"));
    } else {
      const auto w = sc.numbers("rho_weights");
      if (w.size() != 3) sc.fail(root["controller"]["rho_weights"].node(), "rho_weights", "needs 3 values (id, iq - i*, w - w*)");
      for (double v : w) if (!(v > 0)) sc.fail(root["controller"]["rho_weights"].node(), "rho_weights", "every weight must be > 0");
      d.paper.rho = Eigen::Vector3d(w[0], w[1], w[2]);
    }
  } else {
    RobustController& r = d.robust;
    r.gamma = sc.nonneg("gamma", false, 0.0);
    r.lambda_d_per_s = sc.positive("lambda_d_per_s");
    const auto w = sc.numbers("W_process");
    if (w.size() != 5) sc.fail(root["controller"]["W_process"].node(), "W_process", "needs 5 values (a, b, x3, delta, d)");
    for (double v : w) if (!(v >= 0)) sc.fail(root["controller"]["W_process"].node(), "W_process", "every intensity must be >= 0");
    r.W_process = Eigen::Map<const Eigen::VectorXd>(w.data(), 5);
    r.meas_noise_A = sc.positive("meas_noise_A");
    r.q_ab = sc.positive("q_ab");
    r.q_x3 = sc.positive("q_x3");
    r.q_delta = sc.positive("q_delta");
    r.q_theta = sc.positive("q_theta");
    r.r_nu = sc.positive("r_nu");
    r.r_u3 = sc.positive("r_u3");
    r.hold_current_A = sc.nonneg("hold_current_A");
    r.hold_full_radps = sc.nonneg("hold_full_radps");
    r.hold_zero_radps = sc.positive("hold_zero_radps");
    if (!(r.hold_zero_radps > r.hold_full_radps)) sc.fail(root["controller"]["hold_zero_radps"].node(), "hold_zero_radps", "must be > hold_full_radps");
    r.run_current_A = sc.nonneg("run_current_A", false, 0.0);
    if (!(r.run_current_A <= r.hold_current_A)) sc.fail(root["controller"]["run_current_A"].node(), "run_current_A", "must be <= hold_current_A");
    r.design_R_ohm = sc.nonneg("design_R_ohm", false, d.motor.R_ohm);
    r.emf_start_radps = sc.nonneg("emf_start_radps");
    r.emf_full_radps = sc.positive("emf_full_radps");
    if (!(r.emf_full_radps > r.emf_start_radps)) sc.fail(root["controller"]["emf_full_radps"].node(), "emf_full_radps", "must be > emf_start_radps");
  }
  sc.finish();

  // Declared uncertainty box.
  Section sb = top.sub("robustness", false);
  if (sb.present()) {
    Robustness& b = d.box;
    b.present = true;
    auto range = [&](const char* key, double& lo, double& hi) {
      const auto v = sb.numbers(key);
      const toml::node* n = root["robustness"][key].node();
      if (v.size() != 2) sb.fail(n, key, "needs 2 values [low, high] (multiples of the motor's value)");
      if (!(v[0] > 0 && v[0] <= 1 && v[1] >= 1 && v[1] <= 10)) sb.fail(n, key, "needs 0 < low <= 1 <= high <= 10");
      lo = v[0];
      hi = v[1];
    };
    range("R_scale", b.R_lo, b.R_hi);
    range("L_scale", b.L_lo, b.L_hi);
    b.R_hat_error = sb.nonneg("R_hat_error", false, 0.0);
    if (!(b.R_hat_error < 1.0)) sb.fail(root["robustness"]["R_hat_error"].node(), "R_hat_error", "must be < 1 (a fraction of the nominal R)");
    if (sb.has("L_hat_band")) {
      const auto v = sb.numbers("L_hat_band");
      const toml::node* n = root["robustness"]["L_hat_band"].node();
      if (v.size() != 2) sb.fail(n, "L_hat_band", "needs 2 values [low, high] (L_ctrl / L)");
      if (!(v[0] > 0 && v[0] <= 1 && v[1] >= 1 && v[1] <= 10)) sb.fail(n, "L_hat_band", "needs 0 < low <= 1 <= high <= 10");
      b.Lb_lo = v[0];
      b.Lb_hi = v[1];
    }
    b.check = sb.choice("check", {"require", "report"}, false, "report");
    if (d.family != "robust") throw InputError(path + ": table [robustness] is implemented for family 'robust' only");
    sb.finish();
  }

  // Scheduling grid.
  Section sg = top.sub("grid", true);
  d.grid.variable = sg.choice("variable", {"i_star_A", "omega_star_radps"});
  const std::string expect = d.family == "paper" ? "i_star_A" : "omega_star_radps";
  if (d.grid.variable != expect) {
    sg.fail(root["grid"]["variable"].node(), "variable", "family '" + d.family + "' is scheduled on '" + expect + "'");
  }
  const bool uniform = sg.has("min") || sg.has("max");
  const bool segments = sg.has("edges");
  const bool from_ref = sg.has("from_reference");
  if (int(uniform) + int(segments) + int(from_ref) != 1) {
    throw InputError(path + ": table [grid] needs exactly one of: 'grid.min'/'grid.max'/'grid.points' "
                     "(uniform), 'grid.edges'/'grid.steps' (piecewise uniform), or "
                     "'grid.from_reference'/'grid.margin'/'grid.points'");
  }
  std::vector<double>& g = d.grid.values;
  if (uniform || from_ref) {
    const long long n = sg.integer("points");
    if (n < 2 || n > 512) sg.fail(root["grid"]["points"].node(), "points", "must be 2..512");
    double lo, hi;
    if (uniform) {
      lo = sg.num("min");
      hi = sg.num("max");
      if (!(hi > lo)) sg.fail(root["grid"]["max"].node(), "max", "must be > grid.min");
      d.grid.how = "uniform, " + std::to_string(n) + " points";
    } else {
      if (!sg.boolean("from_reference", true, false)) sg.fail(root["grid"]["from_reference"].node(), "from_reference", "set to true or give min/max");
      if (!d.reference.present) throw InputError(path + ": grid.from_reference = true needs a [reference] table");
      const double margin = sg.nonneg("margin");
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
      d.grid.how = "derived from the reference with a margin of " + Section::fmt(margin) +
                   " of the span, " + std::to_string(n) + " points";
    }
    for (long long k = 0; k < n; ++k) g.push_back(lo + (hi - lo) * double(k) / double(n - 1));
  } else {
    const auto edges = sg.numbers("edges");
    const auto steps = sg.numbers("steps");
    if (edges.size() < 2) sg.fail(root["grid"]["edges"].node(), "edges", "needs at least 2 values");
    if (steps.size() + 1 != edges.size()) sg.fail(root["grid"]["steps"].node(), "steps", "needs one value per segment (" + std::to_string(edges.size() - 1) + ")");
    g.push_back(edges[0]);
    for (size_t s = 0; s < steps.size(); ++s) {
      const double len = edges[s + 1] - edges[s];
      if (!(len > 0)) sg.fail(root["grid"]["edges"].node(), "edges", "must be strictly increasing");
      if (!(steps[s] > 0)) sg.fail(root["grid"]["steps"].node(), "steps", "must be > 0");
      const double nseg = std::round(len / steps[s]);
      if (std::abs(nseg * steps[s] - len) > 1e-9 * std::max(1.0, len)) {
        sg.fail(root["grid"]["steps"].node(), "steps", "step " + Section::fmt(steps[s]) + " does not divide segment " + std::to_string(s));
      }
      for (int k = 1; k <= int(nseg); ++k) g.push_back(edges[s] + len * k / nseg);
    }
    if (g.size() > 512) sg.fail(root["grid"]["steps"].node(), "steps", "more than 512 grid points");
    d.grid.how = "piecewise uniform, " + std::to_string(g.size()) + " points";
  }
  // Adaptive refinement: budget (fraction of range) and the point cap.
  d.grid.interp_budget = sg.positive("interp_budget", false, 1e-3);
  if (sg.has("interp_budget") && !(d.grid.interp_budget < 1.0)) {
    sg.fail(root["grid"]["interp_budget"].node(), "interp_budget",
            "must be < 1 (a fraction of each entry's range; got " + Section::fmt(d.grid.interp_budget) + ")");
  }
  const long long cap = sg.integer("max_points", false, ctl::kGainTableMaxPoints);
  if (cap < 2 || cap > ctl::kGainTableMaxPoints) {
    sg.fail(root["grid"]["max_points"].node(), "max_points",
            "must be 2.." + std::to_string(ctl::kGainTableMaxPoints) + " (the firmware table format's limit)");
  }
  if (static_cast<size_t>(cap) < g.size()) {
    sg.fail(root["grid"]["max_points"].node(), "max_points",
            "is " + std::to_string(cap) + " but the base grid already has " + std::to_string(g.size()) + " points");
  }
  d.grid.max_points = static_cast<int>(cap);
  d.grid.base = g;
  sg.finish();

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
          o << path << ": [grid] does not cover the reference: " << d.grid.variable << " = " << v
            << " at t = " << t << " s is outside [" << g.front() << ", " << g.back() << "]";
          throw InputError(o.str());
        }
      }
    }
  }
  top.finish();
  return d;
}

}  // namespace hinf::gains
