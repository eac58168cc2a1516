// hinf_gains: offline gain-table generator (see tools/hinf_gains/README.md).
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include "config/exit_codes.h"
#include "image.h"
#include "run.h"

namespace {

namespace exit_code = hinf::exit_code;

constexpr const char* kUsage =
    "usage: hinf_gains DESIGN.toml [options]\n"
    "\n"
    "Reads a design file (and the motor file it names), solves the Riccati equations at every\n"
    "grid point, checks them, discretises the compensator exactly for the firmware's sample\n"
    "period, quantises the table and writes three files:\n"
    "  <name>_gains.h    C++ header for the firmware (constexpr table, CRC-32)\n"
    "  <name>_gains.csv  the solutions in SI units, full double precision\n"
    "  <name>_report.md  everything checked, human-readable\n"
    "Nothing is written when an input or a check fails.\n"
    "\n"
    "options:\n"
    "  -o, --out-dir DIR        write the three files into DIR (default: current directory)\n"
    "      --header PATH        write the header to PATH instead\n"
    "      --csv PATH           write the CSV to PATH instead\n"
    "      --report PATH        write the report to PATH instead\n"
    "      --motor PATH         use this motor file instead of the one the design names\n"
    "      --board PATH         board whose per-unit bases the motor is checked at (default:\n"
    "                           the repository's config/boards/nucleo_g431rb_ihm07m1.toml)\n"
    "      --image PATH         write the run-time table image to PATH (default <dir>/<design>_gains.bin)\n"
    "      --discrete-check require|report\n"
    "                           override the design's [firmware] discrete_check\n"
    "      --no-dre             skip the differential Riccati equations along the reference\n"
    "  -q, --quiet              print errors and warnings only\n"
    "  -h, --help               this text\n"
    "\n"
    "exit status (the table of host_sim/README.md): 0 ok; 1 internal error; 2 usage error, bad\n"
    "input (design or motor file) or an output that cannot be written; 4 a design check failed (no\n"
    "stabilising solution, a condition, the discrete loop, the interpolation budget) or the motor\n"
    "does not fit the firmware's fixed-point paths.\n";

bool write_file(const std::string& path, const std::string& text) {
  std::error_code ec;
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  // Write to a temporary file then rename, so a reader never sees a half-written table.
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary);
    if (!f) return false;
    f << text;
    if (!f.good()) return false;
  }
  std::filesystem::rename(tmp, path, ec);
  return !ec;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace hinf::gains;
  std::string design, out_dir = ".", header, csv, report, motor, board, image;
  RunOptions opt;
  bool quiet = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* what) -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "hinf_gains: option %s needs %s\n%s", a.c_str(), what, kUsage);
        std::exit(exit_code::usage);
      }
      return argv[++i];
    };
    if (a == "-h" || a == "--help") { std::fputs(kUsage, stdout); return exit_code::ok; }
    else if (a == "-o" || a == "--out-dir") out_dir = value("a directory");
    else if (a == "--header") header = value("a path");
    else if (a == "--csv") csv = value("a path");
    else if (a == "--report") report = value("a path");
    else if (a == "--motor") motor = value("a path");
    else if (a == "--board") board = value("a path");
    else if (a == "--image") image = value("a path");
    else if (a == "--discrete-check") {
      opt.discrete_check = value("require or report");
      if (opt.discrete_check != "require" && opt.discrete_check != "report") {
        std::fprintf(stderr, "hinf_gains: --discrete-check must be 'require' or 'report', got '%s'\n", opt.discrete_check.c_str());
        return exit_code::usage;
      }
    }
    else if (a == "--no-dre") opt.dre = false;
    else if (a == "-q" || a == "--quiet") quiet = true;
    else if (!a.empty() && a[0] == '-') { std::fprintf(stderr, "hinf_gains: unknown option '%s'\n%s", a.c_str(), kUsage); return exit_code::usage; }
    else if (design.empty()) design = a;
    else { std::fprintf(stderr, "hinf_gains: more than one design file ('%s', '%s')\n", design.c_str(), a.c_str()); return exit_code::usage; }
  }
  if (design.empty()) { std::fprintf(stderr, "hinf_gains: no design file given\n%s", kUsage); return exit_code::usage; }

  RunOutputs out;
  hinf::config::Board bd;
  Design d;
  try {
    d = load_design(design, motor);
    // the motor against the firmware's fixed-point paths (firmware/control/motor_limits.h)
    if (board.empty()) board = HINF_GAINS_DEFAULT_BOARD;
    bd = hinf::config::load_board(board);
    if (std::string why = motor_range_error(d.motor, bd); !why.empty() || !(why = adapt_range_error(d, bd)).empty()) {
      std::fprintf(stderr, "hinf_gains: check failed: %s\n", why.c_str());
      return exit_code::check_failed;
    }
    if (!quiet)
      for (const auto& n : d.notes) std::fprintf(stderr, "hinf_gains: note: %s\n", n.c_str());
    out = run_design(d, opt);
  } catch (const InputError& e) {
    std::fprintf(stderr, "hinf_gains: error: %s\n", e.what());
    return exit_code::usage;
  } catch (const CheckError& e) {
    std::fprintf(stderr, "hinf_gains: check failed: %s\n", e.what());
    return exit_code::check_failed;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hinf_gains: internal error: %s\n", e.what());
    return exit_code::internal;
  }
  for (const auto& w : out.warnings) std::fprintf(stderr, "hinf_gains: WARNING: %s\n", w.c_str());
  const std::filesystem::path dir(out_dir);
  if (header.empty()) header = (dir / out.header_name).string();
  if (csv.empty()) csv = (dir / out.csv_name).string();
  if (report.empty()) report = (dir / out.report_name).string();
  for (const auto& [path, text] : {std::pair{header, &out.header}, {csv, &out.csv}, {report, &out.report}}) {
    if (!write_file(path, *text)) {
      std::fprintf(stderr, "hinf_gains: error: cannot write '%s'\n", path.c_str());
      return exit_code::usage;
    }
  }
  if (image.empty()) image = (dir / (out.table.design_name + "_gains.bin")).string();
  {
    const std::vector<std::uint8_t> img = write_image(out.table, out.quant, d.motor, bd);
    if (!write_file(image, std::string(img.begin(), img.end()))) {
      std::fprintf(stderr, "hinf_gains: error: cannot write '%s'\n", image.c_str());
      return exit_code::usage;
    }
    if (!quiet) std::printf("hinf_gains: wrote %s (%zu bytes, run-time table image)\n", image.c_str(), img.size());
  }
  if (!quiet) {
    const RunFigures& f = out.fig;
    std::printf("hinf_gains: wrote %s, %s, %s\n", header.c_str(), csv.c_str(), report.c_str());
    std::printf("  max Riccati residual %.2e (SI) %.2e (balanced); second method %.2e; interpolation %.2e of range\n",
                f.max_residual_rel, f.max_residual_rel_scaled, f.max_second_method_diff, f.max_interp_err_of_range);
    std::printf("  discrete loop: max spectral radius %.6f (points), %.6f (midpoints): %s\n", f.rho_delay_max, f.rho_delay_mid_max,
                f.discrete_ok ? "stable" : "UNSTABLE");
    if (f.dre_steps) std::printf("  DRE vs frozen table: P %.2e, used Z %.2e (%ld steps)\n", f.dre_P_max_rel, f.dre_Z_used_max_rel, f.dre_steps);
  }
  return exit_code::ok;
}
