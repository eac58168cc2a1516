// hinf_config: the firmware's constants from a motor or board file, and the key reference of
// every config file kind (see tools/config/README.md).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "config/board.h"
#include "config/header.h"
#include "config/motor.h"
#include "config/schemas.h"

namespace {

constexpr const char* kUsage =
    "usage: hinf_config header motor|board FILE.toml OUT.h\n"
    "           write the firmware's compile-time constants of a motor or board file to OUT.h\n"
    "           (only when the text changes, so the firmware is not rebuilt for nothing)\n"
    "       hinf_config keys motor|board|design|scenario\n"
    "           print the keys of a file kind (markdown: key, type, range, default, meaning)\n"
    "       hinf_config readme README.md [--update]\n"
    "           check that every key table between '<!-- keys:KIND -->' and '<!-- /keys -->' is\n"
    "           current (--update: rewrite them)\n"
    "\n"
    "exit status: 0 ok; 1 usage error; 2 bad input (a config file); 3 a key table is out of date;\n"
    "4 cannot write the output.\n";

int usage(const std::string& why) {
  std::fprintf(stderr, "hinf_config: %s\n%s", why.c_str(), kUsage);
  return 1;
}

bool read_file(const std::string& path, std::string& text) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return false;
  std::ostringstream o;
  o << f.rdbuf();
  text = o.str();
  return true;
}

// Writes through a temporary file and a rename: a reader never sees half a header.
bool write_if_changed(const std::string& path, const std::string& text) {
  std::string old;
  if (read_file(path, old) && old == text) return true;
  std::error_code ec;
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary);
    if (!(f << text)) return false;
  }
  std::filesystem::rename(tmp, path, ec);
  return !ec;
}

// The README with every marked key table replaced by the schema's; "" if a marker is broken.
std::string with_current_tables(const std::string& text, std::string& error) {
  const std::string open = "<!-- keys:", close = "<!-- /keys -->";
  std::string out;
  std::size_t pos = 0;
  for (;;) {
    const std::size_t a = text.find(open, pos);
    if (a == std::string::npos) break;
    const std::size_t a_end = text.find("-->", a);
    const std::size_t b = text.find(close, a);
    if (a_end == std::string::npos || b == std::string::npos || b < a_end) {
      error = "unterminated '" + open + "' marker";
      return "";
    }
    std::string kind = text.substr(a + open.size(), a_end - a - open.size());
    kind.erase(kind.find_last_not_of(' ') + 1);
    const hinf::config::Schema* s = hinf::config::schema_of(kind);
    if (!s) {
      error = "no file kind '" + kind + "' (motor, board, design, scenario)";
      return "";
    }
    out += text.substr(pos, a_end + 3 - pos) + "\n" + hinf::config::keys_markdown(*s);
    pos = b;
  }
  return out + text.substr(pos);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace hinf::config;
  const std::vector<std::string> a(argv + 1, argv + argc);
  if (a.empty()) return usage("no command given");
  if (a[0] == "-h" || a[0] == "--help") {
    std::fputs(kUsage, stdout);
    return 0;
  }
  try {
    if (a[0] == "header") {
      if (a.size() != 4) return usage("header needs KIND FILE.toml OUT.h");
      std::string text;
      if (a[1] == "motor") text = motor_header(load_motor(a[2]));
      else if (a[1] == "board") text = board_header(load_board(a[2]));
      else return usage("header: KIND must be 'motor' or 'board', got '" + a[1] + "'");
      if (!write_if_changed(a[3], text)) {
        std::fprintf(stderr, "hinf_config: error: cannot write '%s'\n", a[3].c_str());
        return 4;
      }
      return 0;
    }
    if (a[0] == "keys") {
      if (a.size() != 2) return usage("keys needs KIND");
      const Schema* s = schema_of(a[1]);
      if (!s) return usage("keys: no file kind '" + a[1] + "' (motor, board, design, scenario)");
      std::fputs(keys_markdown(*s).c_str(), stdout);
      return 0;
    }
    if (a[0] == "readme") {
      const bool update = a.size() == 3 && a[2] == "--update";
      if (a.size() != 2 && !update) return usage("readme needs README.md [--update]");
      std::string text, error;
      if (!read_file(a[1], text)) {
        std::fprintf(stderr, "hinf_config: error: %s: cannot read\n", a[1].c_str());
        return 2;
      }
      const std::string now = with_current_tables(text, error);
      if (!error.empty()) {
        std::fprintf(stderr, "hinf_config: error: %s: %s\n", a[1].c_str(), error.c_str());
        return 2;
      }
      if (now == text) return 0;
      if (update) {
        if (write_if_changed(a[1], now)) return 0;
        std::fprintf(stderr, "hinf_config: error: cannot write '%s'\n", a[1].c_str());
        return 4;
      }
      std::fprintf(stderr, "hinf_config: %s: a key table differs from the schema (tools/config/src/schemas.cpp); "
                   "run: hinf_config readme %s --update\n", a[1].c_str(), a[1].c_str());
      return 3;
    }
    return usage("unknown command '" + a[0] + "'");
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "hinf_config: error: %s\n", e.what());
    return 2;
  }
}
