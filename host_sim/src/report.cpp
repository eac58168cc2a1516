// `hil report` (see sim/runner.h): every scenario x design x angle source, report.md.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "report_runs.h"
#include "sim/outcome.h"
#include "sim/runner.h"

namespace hinf::sim {

namespace fs = std::filesystem;

namespace {

// One bound of a verdict: the measured value must not exceed it (NaN bound: not checked).
struct Bound {
  const char* what;
  double measured, bound;
  const char* unit;
};

// "PASS", or "FAIL: speed error 897 > 75 rpm; fault loss_of_sync"; "—" without any bound. A run
// whose outcome differs from its [expect] fails whatever its numbers.
std::string verdict(const std::vector<Bound>& bounds, const Outcome& o) {
  std::ostringstream why;
  why << std::setprecision(3);
  bool any = false, failed = false;
  for (const Bound& b : bounds) {
    if (!std::isfinite(b.bound)) continue;
    any = true;
    if (std::isfinite(b.measured) && b.measured <= b.bound) continue;
    why << (failed ? "; " : "") << b.what << " ";
    if (std::isfinite(b.measured)) {
      why << b.measured << " > " << b.bound << " " << b.unit;
    } else {
      why << "not measured";
    }
    failed = true;
  }
  if (!any) return "—";
  if (!o.as_expected) why << (failed ? "; " : "") << (o.observed == "none" ? std::string("no fault") : "fault " + o.observed), failed = true;
  return failed ? "FAIL: " + why.str() : "PASS";
}

std::string row_dir(const std::string& scenario, const std::string& design, const std::string& angle) {
  return scenario + "_" + design + "_angle_" + (angle == "true" ? "true" : "estimated");
}
}  // namespace

ReportResult run_report(const std::vector<std::string>& files, const RunOptions& opt, const AppHooks& app,
                        const std::vector<std::string>& angles, const std::vector<std::string>& designs,
                        const std::vector<double>& initial_angles) {
  struct Row {
    Scenario sc;
    std::string angle, design;
    Metrics m;
    std::string status;  // "" ok, else why there are no numbers
  };
  std::vector<Scenario> scs;
  for (const std::string& f : files) scs.push_back(load_scenario(f));
  std::sort(scs.begin(), scs.end(), [](const Scenario& a, const Scenario& b) { return a.figure < b.figure; });
  std::vector<Row> rows;
  for (const Scenario& sc : scs) {
    std::vector<std::string> ds = designs;
    // A scenario whose own design is not in the list is about that design (Fig. 3:
    // paper_without_hinf, the paper's law without its H-infinity layer): it runs with that design
    // alone. With any other design it is the same run as another figure's (Fig. 3 = Fig. 4).
    const std::string own = opt.design.empty() ? sc.design : opt.design;
    if (std::find(ds.begin(), ds.end(), own) == ds.end()) ds = {own};
    std::vector<std::string> as = angles;
    if (as.empty()) as.push_back(opt.angle.empty() ? sc.angle_source : opt.angle);
    for (const std::string& d : ds)
      for (const std::string& a : as) rows.push_back({sc, a, d, {}, ""});
  }
  ReportResult res;
  double sim_total = 0, wall_total = 0;
  std::string controller;
  for (std::size_t k = 0; k < rows.size(); ++k) {
    Row& r = rows[k];
    std::fprintf(stderr, "hil report: run %zu of %zu: %s, design %s, angle %s\n", k + 1, rows.size(), r.sc.name.c_str(),
                 r.design.c_str(), r.angle.c_str());
    RunOptions o = opt;
    o.angle = r.angle;
    o.design = r.design;
    o.out_dir = (fs::path(opt.out_dir) / row_dir(r.sc.name, r.design, r.angle)).string();
    try {
      r.m = run_scenario(r.sc, o, app);
      sim_total += r.m.duration_s;
      wall_total += r.m.wall_s;
      controller = r.m.controller;
      ++res.runs_ok;
    } catch (const SimError& e) {
      const std::string msg = e.what();
      if (msg.find("refused a command") != std::string::npos) {
        r.status = "not supported by the controller (" + msg.substr(msg.rfind(':') + 2) + ")";
        ++res.runs_refused;
      } else {
        r.status = "RUN STOPPED: " + msg;
        ++res.runs_failed;
      }
      std::fprintf(stderr, "hil report: %s (angle %s): %s\n", r.sc.name.c_str(), r.angle.c_str(), r.status.c_str());
    }
  }
  // Initial-angle sweep: each sensorless row that ran without a fault, once per initial rotor angle
  // (metrics only, no files). The acceptance asks for several initial angles; the largest
  // speed error depends on them (the alignment leaves the same rotor position, but the switching
  // events that follow differ), so the report shows the spread, not one sample.
  struct Sweep {
    std::size_t row;
    report_detail::AngleRuns r;
  };
  std::vector<Sweep> sweeps;
  if (!initial_angles.empty()) {
    auto swept = [](const Row& r) { return r.status.empty() && r.angle == "estimated" && r.m.faults.empty(); };
    const std::size_t n_sweep = initial_angles.size() * static_cast<std::size_t>(std::count_if(rows.begin(), rows.end(), swept));
    std::size_t j_sweep = 0;
    for (std::size_t k = 0; k < rows.size(); ++k) {
      const Row& r = rows[k];
      if (!swept(r)) continue;
      Sweep sw{k, {}};
      for (const double th : initial_angles) {
        std::fprintf(stderr, "hil report: initial-angle run %zu of %zu: %s, design %s, angle estimated, initial angle %g rad\n",
                     ++j_sweep, n_sweep, r.sc.name.c_str(), r.design.c_str(), th);
        RunOptions o = opt;
        o.angle = r.angle;
        o.design = r.design;
        if (sw.r.run(r.sc, o, app, th)) {
          sim_total += sw.r.m.back().duration_s;
          wall_total += sw.r.m.back().wall_s;
          ++res.runs_ok;
        } else {
          ++res.runs_failed;
        }
      }
      ReportResult::SweepRow out{r.sc.name, r.design, r.m.max_speed_err_rpm, {}};
      for (std::size_t j = 0; j < sw.r.m.size(); ++j) out.max_speed_err_rpm.push_back(sw.r.stopped[j].empty() ? sw.r.m[j].max_speed_err_rpm : NAN);
      res.sweeps.push_back(std::move(out));
      sweeps.push_back(std::move(sw));
    }
  }
  res.path = (fs::path(opt.out_dir) / "report.md").string();
  std::ofstream md(res.path);
  const auto f = [](double v, int prec = 3) { return report_detail::fmt_num(v, prec); };
  md << "# hinf-drive: paper figures vs the emulator\n\n";
  md << "Generated by `hil report`. Each scenario ran cycle by cycle (20 kHz PWM, dead time, 12-bit ADC, "
        "stationary-frame motor with the true angle, one-period computation delay) with the firmware application "
        "linked into `hil`.\n\n";
  md << "Controller: **" << (controller.empty() ? "(no successful run)" : controller) << "** (design and angle source per "
     << "row). Maxima over t ≥ settle time (stated per row), peaks over the whole run; iq − i* against the firmware's "
     << "published i* (probe `i_ref_uA`), else (21) of the scenario reference.\n\n";
  if (controller.rfind("standin", 0) == 0) {
    md << "**Note:** `standin-pi` is the emulator's stand-in controller (PI current and speed loops on the encoder angle), "
          "not the paper's H∞ law: it ignores the design name and has no angle estimator, so these rows validate the "
          "emulator and the scenario inputs, not the paper's claims.\n\n";
  }
  md << "The last two columns judge each row: **vs paper** against the paper's reported values of the figure (max abs(id), "
        "max abs(iq − i*), max speed error, where the paper gives them), **vs target** against the project's own target "
        "([target] of the scenario: max speed error, max abs(angle error), voltage-limited share, for the design and angle "
        "source it names); a row whose outcome differs from the scenario's [expect] (no fault by default) fails both (a column without a bound for the row says —).\n\n";
  md << "| fig | scenario (design, angle) | paper: max abs(id) | measured max abs(id) A | paper: iq − i* | measured max abs(iq − i*) A | "
        "paper: speed error | measured max speed error rpm (rms) | max abs(angle error) rad | voltage-limited % | peak phase V / A | faults | "
        "settle s | vs paper | vs target |\n";
  md << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  int paper_rows = 0, paper_pass = 0, target_rows = 0, target_pass = 0;
  for (const Row& r : rows) {
    const Scenario& s = r.sc;
    const Metrics& m = r.m;
    const std::string dir = row_dir(s.name, r.design, r.angle);
    const std::string design = r.design;
    const std::string paper_speed = s.paper_text.empty() ? f(s.paper_max_speed_err_rpm) : s.paper_text;
    if (!r.status.empty()) {
      md << "| " << s.figure << " | " << s.name << " (`" << design << "`, `" << r.angle << "`) | " << f(s.paper_max_abs_id_A)
         << " | — | " << f(s.paper_max_abs_iq_err_A) << " | — | " << paper_speed << " | " << r.status << " | — | — | — | — | — | — | — |\n";
      continue;
    }
    const Outcome oc = outcome(s, m);
    const double angle_err = m.angle_published ? m.max_abs_angle_err_rad : NAN;
    const std::string vs_paper = verdict({{"max abs(id)", m.max_abs_id_A, s.paper_max_abs_id_A, "A"},
                                          {"max abs(iq − i*)", m.max_abs_iq_err_A, s.paper_max_abs_iq_err_A, "A"},
                                          {"speed error", m.max_speed_err_rpm, s.paper_max_speed_err_rpm, "rpm"}},
                                         oc);
    const std::string vs_target =
        s.target_applies(r.design, r.angle)
            ? verdict({{"speed error", m.max_speed_err_rpm, s.target_max_speed_err_rpm, "rpm"},
                       {"angle error", angle_err, s.target_max_abs_angle_err_rad, "rad"},
                       {"voltage-limited", 100.0 * m.voltage_limited_fraction, s.target_max_voltage_limited_pct, "%"}},
                      oc)
            : "—";
    if (vs_paper != "—") ++paper_rows, paper_pass += vs_paper == "PASS";
    if (vs_target != "—") ++target_rows, target_pass += vs_target == "PASS";
    std::string faults = m.faults.empty() ? "none" : std::to_string(m.faults.size()) + ": " + m.faults.front().kind;
    md << "| " << s.figure << " | [" << s.name << "](" << dir << "/plot.png) (`" << m.design << "`, `" << m.angle_source
       << "`, " << m.motor << ") | " << f(s.paper_max_abs_id_A) << " | " << f(m.max_abs_id_A) << " | " << f(s.paper_max_abs_iq_err_A) << " | "
       << f(m.max_abs_iq_err_A) << " | " << paper_speed << " | " << f(m.max_speed_err_rpm, 4) << " ("
       << f(m.rms_speed_err_rpm, 3) << ") | " << (m.angle_published ? f(m.max_abs_angle_err_rad) : "—") << " | "
       << f(100.0 * m.voltage_limited_fraction, 3) << " | " << f(m.peak_phase_voltage_V) << " / " << f(m.peak_phase_current_A)
       << " | " << faults << " | " << f(m.settle_time_s) << " | " << vs_paper << " | " << vs_target << " |\n";
  }
  md << "\nThe paper's figure met in " << paper_pass << " of " << paper_rows << " rows that it reports; the project's target met in "
     << target_pass << " of " << target_rows << " rows it applies to.";
  std::string targets;
  for (const Scenario& s : scs) {
    if (!s.has_target()) continue;
    targets += "\n- **" + s.name + "** (design " + (s.target_design.empty() ? "any" : s.target_design) + ", angle " +
               (s.target_angle_source.empty() ? "any" : s.target_angle_source) + ")" + (s.target_text.empty() ? "" : ": " + s.target_text);
  }
  if (!targets.empty()) md << " Targets:\n" << targets;
  md << "\n";
  if (!initial_angles.empty()) {
    md << "\n## Initial rotor angle\n\nThe rows above start from each scenario's initial rotor angle ([initial] theta_rad, "
          "default 0). Below, every sensorless row that ran without a fault is repeated from each angle of "
          "`--initial-angles`: the largest speed error after the settle time per angle, then the worst and the median "
          "over the angles; the worst max abs(angle error) and voltage-limited share; faults.\n\n";
    md << "| fig | scenario (design) | initial angles rad | max speed error rpm, per angle | worst | median | "
          "worst max abs(angle error) rad | worst voltage-limited % | faults |\n";
    md << "|---|---|---|---|---|---|---|---|---|\n";
    for (const Sweep& sw : sweeps) {
      const Row& r = rows[sw.row];
      std::ostringstream th, per, faults;
      std::vector<double> ok;
      double worst_angle = 0, worst_lim = 0;
      int n_fault = 0;
      for (std::size_t k = 0; k < initial_angles.size(); ++k) {
        th << (k ? ", " : "") << f(initial_angles[k]);
        const Metrics& m = sw.r.m[k];
        if (!sw.r.stopped[k].empty()) {
          per << (k ? ", " : "") << "stopped";
          faults << (n_fault++ ? "; " : "") << f(initial_angles[k]) << " rad: " << sw.r.stopped[k];
          continue;
        }
        per << (k ? ", " : "") << f(m.max_speed_err_rpm, 3);
        if (!m.faults.empty()) {
          faults << (n_fault++ ? "; " : "") << f(initial_angles[k]) << " rad: " << m.faults.front().kind;
          continue;  // a faulted run's speed error is the coast-down, not the law's: not in worst/median
        }
        ok.push_back(m.max_speed_err_rpm);
        worst_angle = std::max(worst_angle, m.max_abs_angle_err_rad);
        worst_lim = std::max(worst_lim, 100.0 * m.voltage_limited_fraction);
      }
      std::sort(ok.begin(), ok.end());
      const double med = ok.empty() ? NAN : (ok.size() % 2 ? ok[ok.size() / 2] : 0.5 * (ok[ok.size() / 2 - 1] + ok[ok.size() / 2]));
      md << "| " << r.sc.figure << " | " << r.sc.name << " (`" << r.design << "`) | " << th.str() << " | " << per.str() << " | "
         << (ok.empty() ? std::string("—") : f(ok.back(), 3)) << " | " << f(med, 3) << " | " << (ok.empty() ? "—" : f(worst_angle))
         << " | " << (ok.empty() ? "—" : f(worst_lim, 2)) << " | " << (n_fault ? std::to_string(n_fault) + ": " + faults.str() : "none")
         << " |\n";
    }
  }
  md << "\nScenario descriptions:\n\n";
  for (const Scenario& s : scs) md << "- **" << s.name << "** (" << fs::path(s.file).filename().string() << "): " << s.description << "\n";
  md << "\nEmulated " << f(sim_total, 4) << " s in " << f(wall_total, 3) << " s of wall time (real-time factor "
     << f(wall_total > 0 ? sim_total / wall_total : 0, 3) << ", including trace output). Runs: " << res.runs_ok << " ok, "
     << res.runs_refused << " not supported by the controller, " << res.runs_failed << " stopped.\n";
  return res;
}

}  // namespace hinf::sim
