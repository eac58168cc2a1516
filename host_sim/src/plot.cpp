// Run plot (see plot.h).
#include "plot.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>

namespace hinf::sim {

namespace {
std::string shell_quote(const std::string& s) {
  std::string r = "'";
  for (char c : s) r += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return r + "'";
}
}  // namespace

bool write_plot(const std::string& python, const std::string& plot_script, const std::string& out_dir, const std::string& title) {
  if (python.empty() || plot_script.empty()) {
    std::fprintf(stderr, "hil: no Python with matplotlib configured (HINF_PYTHON): plot skipped\n");
    return false;
  }
  const std::filesystem::path png = std::filesystem::path(out_dir) / "plot.png";
  std::error_code ec;
  std::filesystem::remove(png, ec);  // a plot.png left from an earlier run must not pass for this one
  const std::string cmd = shell_quote(python) + " " + shell_quote(plot_script) + " " + shell_quote(out_dir) + " " + shell_quote(title);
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
