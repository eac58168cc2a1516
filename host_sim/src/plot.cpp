// Run plot (see plot.h).
#include "plot.h"

#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>

namespace hinf::sim {

namespace {
std::string shell_quote(const std::string& s) {
  std::string r = "'";
  for (char c : s) r += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return r + "'";
}
}  // namespace

std::vector<std::string> plot_arguments(const Scenario& sc, const std::string& design, const std::string& angle_source) {
  std::vector<std::string> a = {sc.name + ": design " + design + ", angle " + angle_source + ", motor " + sc.motor.name};
  if (!sc.description.empty()) a.insert(a.end(), {"--subtitle", sc.description});
  auto band = [&a](const char* flag, const char* key, double v) {
    if (!std::isfinite(v)) return;
    std::ostringstream o;
    o << std::setprecision(9) << key << "=" << v;
    a.insert(a.end(), {flag, o.str()});
  };
  band("--paper", "max_speed_err_rpm", sc.paper_max_speed_err_rpm);
  band("--paper", "max_abs_id_A", sc.paper_max_abs_id_A);
  band("--paper", "max_abs_iq_err_A", sc.paper_max_abs_iq_err_A);
  if (sc.target_applies(design, angle_source)) {
    band("--target", "max_speed_err_rpm", sc.target_max_speed_err_rpm);
    band("--target", "max_abs_angle_err_rad", sc.target_max_abs_angle_err_rad);
  }
  return a;
}

bool write_plot(const std::string& python, const std::string& plot_script, const std::string& out_dir,
                const std::vector<std::string>& args) {
  if (python.empty() || plot_script.empty()) {
    std::fprintf(stderr, "hil: no Python with matplotlib configured (HINF_PYTHON): plot skipped\n");
    return false;
  }
  const std::filesystem::path png = std::filesystem::path(out_dir) / "plot.png";
  std::error_code ec;
  std::filesystem::remove(png, ec);  // a plot.png left from an earlier run must not pass for this one
  std::string cmd = shell_quote(python) + " " + shell_quote(plot_script) + " " + shell_quote(out_dir);
  for (const std::string& x : args) cmd += " " + shell_quote(x);
  if (std::system(cmd.c_str()) != 0) {
    std::fprintf(stderr, "hil: warning: the plot script failed (%s)\n", cmd.c_str());
    return false;
  }
  if (!std::filesystem::exists(png)) {
    std::fprintf(stderr, "hil: warning: the plot script wrote no %s\n", png.string().c_str());
    return false;
  }
  return true;
}

}  // namespace hinf::sim
