// hil: run emulator scenarios against the linked firmware application.
//   hil run <scenario.toml> --out <dir> [--design NAME] [--angle true|estimated] [--duration S]
//           [--decimation N] [--no-plot] [--inverter-record] [--tcp PORT] [--pty] [--realtime F]
//   hil report [--scenarios DIR] --out <dir> [--designs A,B] [--angle true|estimated] [--duration S]
//              [--initial-angles A,B,...]
//   hil report --suite tolerance --out <dir> [--angles N] [--design NAME] [--scenarios DIR]
//   (and --motor FILE for both)
// Exit status: config/exit_codes.h (0 ok, 1 internal error, 2 usage or input, 3 run failed,
// 4 outcome differs from the scenario's [expect], 128 + N interrupted by signal N).
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "hal/hal.h"
#include "config/exit_codes.h"
#include "hal_host/nv.h"
#include "sim/identify.h"
#include "sim/outcome.h"
#include "sim/runner.h"
#include "stream_bridge.h"

namespace {

namespace fs = std::filesystem;
namespace exit_code = hinf::exit_code;

const char* kUsage =
    "usage:\n"
    "  hil run <scenario.toml> --out <dir> [options]   run one scenario: trace.csv, metrics.json, plot.png\n"
    "  hil identify --motor <plant.toml> --pole-pairs <p> --out <motor.toml> [--board <file>]\n"
    "             [--seed <n>] [--noise-mA <rms>] [--theta0 <rad>]\n"
    "                                                  run the firmware's identification on the emulated\n"
    "                                                  plant (dead time, 1 mA rms ADC noise) and write the\n"
    "                                                  motor file it measured (config/motors format)\n"
    "  hil report --out <dir> [--scenarios <dir>] [options]\n"
    "                                                  run every fig*.toml scenario with both angle\n"
    "                                                  sources (or the one of --angle), write report.md\n"
    "  hil report --suite tolerance --out <dir> [--angles N] [options]\n"
    "                                                  issue 16's tolerance suite: the scenarios of Figs. 4,\n"
    "                                                  5, 7, 8, 9 and every <scenarios>/tolerance/*.toml, each\n"
    "                                                  from N initial rotor angles (default 32), design\n"
    "                                                  robust_adapt unless --design; report.md\n"
    "                                                  with the matrix (largest speed and angle error, outcome)\n"
    "options:\n"
    "  --design <name>        controller design passed to the firmware (overrides the scenario)\n"
    "  --designs <a,b,...>    report: run every scenario with each design (default: robust_adapt,paper;\n"
    "                         each on the motor of its gain table, config/designs/*.toml)\n"
    "  --initial-angles <a,b,...>  report: repeat every sensorless row that ran without a fault\n"
    "                         from each initial rotor angle (rad, each in [-3.1416, 3.1416], at most\n"
    "                         32) and add the spread of the largest speed error to report.md\n"
    "  --motor <file>         motor file for the emulated plant (overrides the scenario and the table's)\n"
    "  --angle true|estimated angle source given to the firmware (overrides the scenario)\n"
    "  --duration <s>         emulated time (overrides the scenario)\n"
    "  --decimation <n>       write every n-th PWM period to trace.csv (overrides the scenario)\n"
    "  --no-plot              do not run the plot script\n"
    "  --inverter-record      run: also write inverter.csv, per compare interval the true leg voltages\n"
    "                         against the ideal bridge's and the leg currents at the switching edges\n"
    "  --tcp <port>           run: expose the firmware's byte stream (console + frames) on\n"
    "                         127.0.0.1:<port> (0: any free port; the port is printed on stderr)\n"
    "  --pty                  run: expose it on a pseudo-terminal (the path is printed on stderr)\n"
    "  --realtime <f>         with --tcp/--pty: emulated s per wall-clock s (default 1; 0 = unpaced)\n"
    "  --flash <file>         run: the firmware's flash pages (saved parameters) in this file,\n"
    "                         created erased if absent, kept across runs (default: erased, in memory)\n"
    "  --help                 this text\n"
    "A scenario may declare the fault its run should end in ([expect] fault = \"overcurrent\", or a\n"
    "list of names; default: no fault). SIGINT/SIGTERM during `hil run` ends the run after the\n"
    "period in progress: trace.csv and metrics.json cover what ran (\"interrupted\": true), no plot.\n"
    "exit status: 0 ok (run: the outcome the scenario expects); 1 internal error; 2 usage or input\n"
    "error (nothing ran); 3 a run failed (non-finite plant state, the firmware refused a command;\n"
    "report: a row stopped or none ran); 4 run: the outcome differs from the scenario's [expect];\n"
    "128 + N: interrupted by signal N (130 SIGINT, 143 SIGTERM).\n"
    "environment: HINF_PYTHON overrides the Python interpreter used for plots.\n"
    "files: the plot script and the default --scenarios folder are <prefix>/share/hinf-drive/ when\n"
    "installed (cmake --install), else the source tree's.\n";

// A file hil needs at run time (the plot script, the shipped config folder): installed under
// <prefix>/share/hinf-drive (cmake --install), found next to the executable's prefix; in the
// build tree, the source tree's.
fs::path data_path(const std::string& installed, const std::string& in_source) {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path p = exe.parent_path().parent_path() / "share" / "hinf-drive" / installed;
    if (fs::exists(p, ec)) return p;
  }
  return fs::path(HINF_SOURCE_DIR) / in_source;
}

std::string python_path() {
  if (const char* e = std::getenv("HINF_PYTHON"); e && *e) return e;
  std::string p = HINF_PYTHON_PATH;
  if (p.empty() && fs::exists("/usr/bin/python3")) p = "/usr/bin/python3";
  return p;
}

[[noreturn]] void usage_error(const std::string& msg) {
  std::fprintf(stderr, "hil: %s\n%s", msg.c_str(), kUsage);
  std::exit(exit_code::usage);
}

// `hil run`: SIGINT/SIGTERM end the run after the period in progress (RunOptions::stop); the
// handler is reset on entry, so a second signal stops the process at once.
volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void on_stop_signal(int sig) { g_stop_signal = sig; }
void catch_stop_signals() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESETHAND | SA_RESTART;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

double parse_double(const std::string& opt, const char* v) {
  char* end = nullptr;
  const double d = std::strtod(v, &end);
  if (!end || *end != '\0' || !(d > 0) || d > 3600) usage_error(opt + ": expected a positive number of seconds (<= 3600), got '" + v + "'");
  return d;
}

// `hil identify`: exit 0 with the motor file written, 2 bad input, 3 the identification failed
// (the firmware's message on stderr, no file written).
int identify_main(const std::vector<std::string>& args) {
  hinf::sim::IdentifyOptions o;
  o.board_file = (fs::path(HINF_SOURCE_DIR) / "config" / "boards" / "nucleo_g431rb_ihm07m1.toml").string();
  std::string out;
  bool have_p = false;
  for (std::size_t k = 1; k < args.size(); ++k) {
    const std::string& a = args[k];
    auto value = [&]() -> std::string {
      if (k + 1 >= args.size()) usage_error(a + ": missing value");
      return args[++k];
    };
    auto number = [&](double lo, double hi) {
      const std::string v = value();
      char* end = nullptr;
      const double d = std::strtod(v.c_str(), &end);
      if (v.empty() || !end || *end || !(d >= lo && d <= hi))
        usage_error(a + ": expected a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + v + "'");
      return d;
    };
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return exit_code::ok;
    } else if (a == "--motor") {
      o.motor_file = value();
    } else if (a == "--board") {
      o.board_file = value();
    } else if (a == "--out") {
      out = value();
    } else if (a == "--pole-pairs") {
      const double p = number(1, 50);
      if (p != static_cast<int>(p)) usage_error("--pole-pairs: expected an integer 1..50");
      o.pole_pairs = static_cast<int>(p);
      have_p = true;
    } else if (a == "--seed") {
      o.seed = static_cast<std::uint64_t>(number(0, 1e15));
    } else if (a == "--noise-mA") {
      o.noise_A_rms = number(0, 100) * 1e-3;
    } else if (a == "--theta0") {
      o.theta0_rad = number(-3.1416, 3.1416);
    } else {
      usage_error("identify: unexpected argument '" + a + "'");
    }
  }
  if (o.motor_file.empty()) usage_error("identify: --motor <plant.toml> is required");
  if (!have_p) usage_error("identify: --pole-pairs <p> is required");
  if (out.empty()) usage_error("identify: --out <motor.toml> is required");
  const hinf::sim::AppHooks app{&hinf::app::init, &hinf::app::isr_adc_eoc, &hinf::app::background};
  try {
    const hinf::sim::IdentifyResult r = hinf::sim::identify_on_emulator(o, app);
    for (const std::string& l : r.lines) std::fprintf(stderr, "fw: %s\n", l.c_str());
    if (!r.ok) {
      std::fprintf(stderr, "hil: identify failed: %s (no file written)\n", r.error.c_str());
      return exit_code::run_failed;
    }
    const std::string name = fs::path(out).stem().string();
    const std::string text = hinf::sim::identified_motor_toml(r, name, o.motor_file);
    const fs::path tmp = fs::path(out).string() + ".tmp";
    {
      std::FILE* f = std::fopen(tmp.string().c_str(), "w");
      if (!f) usage_error("identify: cannot write " + tmp.string());
      std::fputs(text.c_str(), f);
      if (std::fclose(f) != 0) usage_error("identify: cannot write " + tmp.string());
    }
    hinf::sim::load_motor(tmp.string());  // through the schema before it replaces anything
    fs::rename(tmp, out);
    std::fprintf(stderr, "hil: wrote %s (identification took %.3g s of emulated time)\n", out.c_str(), r.t_s);
    return exit_code::ok;
  } catch (const hinf::sim::ConfigError& e) {
    std::fprintf(stderr, "hil: error: %s\n", e.what());
    return exit_code::usage;
  } catch (const hinf::sim::SimError& e) {
    std::fprintf(stderr, "hil: run stopped: %s\n", e.what());
    return exit_code::run_failed;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hil: internal error: %s\n", e.what());
    return exit_code::internal;
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty()) usage_error("missing command");
  if (args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    std::fputs(kUsage, stdout);
    return exit_code::ok;
  }
  const std::string cmd = args[0];
  if (cmd == "identify") return identify_main(args);
  if (cmd != "run" && cmd != "report") usage_error("unknown command '" + cmd + "'");
  std::string flash_file;  // --flash
  hinf::sim::RunOptions opt;
  opt.progress = true;
  opt.python = python_path();
  opt.plot_script = data_path("plot_run.py", "host_sim/plot/plot_run.py").string();
  std::vector<std::string> designs = {"robust_adapt", "paper"};
  std::vector<double> initial_angles;
  std::string suite = "paper";
  int n_angles = 32;
  hinf::sim::BridgeOptions bridge;
  bool realtime_given = false;
  std::string scenario, scen_dir = data_path("config/scenarios", "config/scenarios").string();
  for (std::size_t k = 1; k < args.size(); ++k) {
    const std::string& a = args[k];
    auto value = [&]() -> const char* {
      if (k + 1 >= args.size()) usage_error(a + ": missing value");
      return args[++k].c_str();
    };
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return exit_code::ok;
    } else if (a == "--out") {
      opt.out_dir = value();
    } else if (a == "--design") {
      opt.design = value();
    } else if (a == "--designs" && cmd == "report") {
      designs.clear();
      std::string v = value(), cur;
      for (char ch : v + ",") {
        if (ch == ',') {
          if (cur.empty()) usage_error("--designs: empty design name in '" + v + "'");
          designs.push_back(cur);
          cur.clear();
        } else {
          cur += ch;
        }
      }
    } else if (a == "--initial-angles" && cmd == "report") {
      initial_angles.clear();
      const std::string v = value();
      std::string cur;
      for (char ch : v + ",") {
        if (ch != ',') {
          cur += ch;
          continue;
        }
        char* end = nullptr;
        const double th = std::strtod(cur.c_str(), &end);
        if (cur.empty() || !end || *end != '\0' || !(th >= -3.1416 && th <= 3.1416)) {
          usage_error("--initial-angles: expected comma-separated angles in rad within [-3.1416, 3.1416], got '" + cur +
                      "' in '" + v + "'");
        }
        initial_angles.push_back(th);
        cur.clear();
      }
      if (initial_angles.size() > 32) usage_error("--initial-angles: at most 32 angles, got " + std::to_string(initial_angles.size()));
    } else if (a == "--suite" && cmd == "report") {
      suite = value();
      if (suite != "paper" && suite != "tolerance") usage_error("--suite: expected 'paper' or 'tolerance', got '" + suite + "'");
    } else if (a == "--angles" && cmd == "report") {
      const char* v = value();
      char* end = nullptr;
      const long n = std::strtol(v, &end, 10);
      if (!end || *end || n < 1 || n > 256) usage_error("--angles: expected an integer 1..256, got '" + std::string(v) + "'");
      n_angles = static_cast<int>(n);
    } else if (a == "--motor") {
      opt.motor_file = value();
    } else if (a == "--angle") {
      opt.angle = value();
      if (opt.angle != "true" && opt.angle != "estimated") usage_error("--angle: expected 'true' or 'estimated', got '" + opt.angle + "'");
    } else if (a == "--duration") {
      opt.duration_s = parse_double(a, value());
    } else if (a == "--decimation") {
      const char* v = value();
      char* end = nullptr;
      const long d = std::strtol(v, &end, 10);
      if (!end || *end || d < 1 || d > 1000000) usage_error("--decimation: expected an integer >= 1, got '" + std::string(v) + "'");
      opt.decimation = static_cast<int>(d);
    } else if (a == "--tcp" && cmd == "run") {
      const char* v = value();
      char* end = nullptr;
      const long p = std::strtol(v, &end, 10);
      if (!end || *end || p < 0 || p > 65535) usage_error("--tcp: expected a port number 0..65535, got '" + std::string(v) + "'");
      bridge.tcp_port = static_cast<int>(p);
    } else if (a == "--pty" && cmd == "run") {
      bridge.pty = true;
    } else if (a == "--realtime" && cmd == "run") {
      const char* v = value();
      char* end = nullptr;
      const double f = std::strtod(v, &end);
      if (!end || *end || !(f >= 0) || f > 1e6) usage_error("--realtime: expected a factor >= 0 (0 = unpaced), got '" + std::string(v) + "'");
      bridge.realtime = f;
      realtime_given = true;
    } else if (a == "--flash" && cmd == "run") {
      flash_file = value();
    } else if (a == "--inverter-record" && cmd == "run") {
      opt.inverter_record = true;
    } else if (a == "--no-plot") {
      opt.plot = false;
    } else if (a == "--scenarios" && cmd == "report") {
      scen_dir = value();
    } else if (!a.empty() && a[0] == '-') {
      usage_error("unknown option '" + a + "'");
    } else if (cmd == "run" && scenario.empty()) {
      scenario = a;
    } else {
      usage_error("unexpected argument '" + a + "'");
    }
  }
  if (opt.out_dir.empty()) usage_error("--out <dir> is required");
  if (!flash_file.empty()) {
    std::string why;
    if (!hinf::hal::host::nv_attach_file(flash_file, why)) usage_error("--flash: " + why);
  }
  if (realtime_given && bridge.tcp_port < 0 && !bridge.pty) usage_error("--realtime: only with --tcp or --pty");
  const hinf::sim::AppHooks app{&hinf::app::init, &hinf::app::isr_adc_eoc, &hinf::app::background};
  try {
    if (cmd == "run") {
      if (scenario.empty()) usage_error("run: missing <scenario.toml>");
      const hinf::sim::Scenario sc = hinf::sim::load_scenario(scenario);
      std::unique_ptr<hinf::sim::StreamBridge> br;
      if (bridge.tcp_port >= 0 || bridge.pty) {
        br = hinf::sim::make_stream_bridge(bridge);
        opt.bridge = br.get();
        opt.progress = false;  // the progress bar would mix with the stream messages on stderr
      }
      catch_stop_signals();
      opt.stop = &g_stop_signal;
      const hinf::sim::Metrics m = hinf::sim::run_scenario(sc, opt, app);
      br.reset();  // flushes and closes the clients
      std::fputs(hinf::sim::metrics_json(m).c_str(), stdout);
      std::fprintf(stderr, "hil: wrote %s/{trace.csv,metrics.json%s}\n", opt.out_dir.c_str(), m.plot_written ? ",plot.png" : "");
      if (m.interrupted) {
        std::fprintf(stderr, "hil: interrupted by signal %d at t = %.6g s of %.6g s: the files cover what ran\n",
                     static_cast<int>(g_stop_signal), m.duration_s, m.requested_duration_s);
        return exit_code::signal_base + static_cast<int>(g_stop_signal);
      }
      const hinf::sim::Outcome o = hinf::sim::outcome(sc, m);
      std::fprintf(stderr, "hil: outcome: %s\n", hinf::sim::describe(o).c_str());
      if (!o.as_expected) return exit_code::check_failed;
    } else if (suite == "tolerance") {
      if (!initial_angles.empty()) usage_error("--initial-angles: not with --suite tolerance (it sweeps --angles N itself)");
      std::vector<std::string> files;
      if (!fs::is_directory(scen_dir)) usage_error("--scenarios: not a directory: " + scen_dir);
      // the paper figures the targets name, then every case of <scenarios>/tolerance
      for (const auto& e : fs::directory_iterator(scen_dir)) {
        const std::string n = e.path().filename().string();
        for (const char* fig : {"fig4_", "fig5_", "fig7_", "fig8_", "fig9_"})
          if (n.rfind(fig, 0) == 0 && e.path().extension() == ".toml") files.push_back(e.path().string());
      }
      const fs::path tol = fs::path(scen_dir) / "tolerance";
      if (!fs::is_directory(tol)) usage_error("--suite tolerance: not a directory: " + tol.string());
      for (const auto& e : fs::directory_iterator(tol))
        if (e.path().extension() == ".toml") files.push_back(e.path().string());
      if (opt.design.empty()) opt.design = "robust_adapt";  // the shipped sensorless design
      const hinf::sim::ReportResult rr = hinf::sim::run_tolerance_report(files, opt, app, n_angles);
      std::fprintf(stderr, "hil: wrote %s (%d runs ok, %d stopped)\n", rr.path.c_str(), rr.runs_ok, rr.runs_failed);
      if (rr.runs_failed > 0) return exit_code::run_failed;
    } else {
      std::vector<std::string> files;
      if (!fs::is_directory(scen_dir)) usage_error("--scenarios: not a directory: " + scen_dir);
      for (const auto& e : fs::directory_iterator(scen_dir)) {
        const std::string n = e.path().filename().string();
        if (n.rfind("fig", 0) == 0 && e.path().extension() == ".toml") files.push_back(e.path().string());
      }
      if (files.empty()) usage_error("no fig*.toml scenario in " + scen_dir);
      // report: both angle sources unless one is asked for
      std::vector<std::string> angles;
      if (opt.angle.empty()) angles = {"true", "estimated"};
      if (!opt.design.empty()) designs = {opt.design};
      const hinf::sim::ReportResult rr = hinf::sim::run_report(files, opt, app, angles, designs, initial_angles);
      std::fprintf(stderr, "hil: wrote %s (%d runs ok, %d not supported by the controller, %d stopped)\n", rr.path.c_str(),
                   rr.runs_ok, rr.runs_refused, rr.runs_failed);
      if (rr.runs_failed > 0) return exit_code::run_failed;
      if (rr.runs_ok == 0) {
        std::fprintf(stderr, "hil: no scenario ran\n");
        return exit_code::run_failed;
      }
    }
  } catch (const hinf::sim::ConfigError& e) {
    std::fprintf(stderr, "hil: error: %s\n", e.what());
    return exit_code::usage;
  } catch (const hinf::sim::SimError& e) {
    std::fprintf(stderr, "hil: run stopped: %s\n", e.what());
    return exit_code::run_failed;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hil: internal error: %s\n", e.what());
    return exit_code::internal;
  }
  return exit_code::ok;
}
