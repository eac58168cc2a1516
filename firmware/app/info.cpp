// Console `info` and `help` (info.h). MAIN LOOP only.
#include "app/info.h"

#include "app/text_line.h"
#include "board/board_config.h"
#include "build_info/build_info.h"
#include "drive/tables_check.h"
#include "motor/motor_config.h"
#include "proto/messages.h"

namespace hinf::app {
namespace {

bool eq(const char* a, const char* b) {
  while (*a && *a == *b) ++a, ++b;
  return *a == *b;
}

TextLine& hex32(TextLine& l, std::uint32_t v) {
  char t[11] = {'0', 'x'};
  for (int k = 0; k < 8; ++k) t[2 + k] = "0123456789abcdef"[(v >> (28 - 4 * k)) & 0xFU];
  t[10] = '\0';
  return l.s(t);
}

// One line per command group: the console's reference (commands.cpp has the details).
constexpr const char* kHelp[] = {
    "help: id | info | status | run | stop | clear | speed rpm|rad_s <v> | ping",
    "help: design pi|paper|paper_without_hinf|robust | angle true|estimated (idle)",
    "help: ref paper31 rpm|rad_s [scale] | ref constant rpm|rad_s <v> | ref zero | limits <a_max> <j_max> (idle)",
    "help: deadtime_comp on|off | deadzone_comp <V> | motor <R L phi p J F KT> (idle)",
    "help: params | get NAME | set NAME VALUE | save (parameters in SI units; save: idle, to flash)",
    "help: keepalive <ms> | inject table_bitflip <word> <bit> (before the boot check)",
};

}  // namespace

bool info_command(const App& a, char* const* tok, int nt) {
  const char* c = tok[0];
  if (eq(c, "help")) {
    if (nt != 1) return TextLine::say("err help: takes no argument"), true;
    for (const char* h : kHelp) TextLine::say(h);
    TextLine::say("ok help");
    return true;
  }
  if (!eq(c, "info")) return false;
  if (nt != 1) return TextLine::say("err info: takes no argument"), true;
  TextLine().s("info firmware hinf-fw ").s(build::kVersion).s(" git ").s(build::kGitHash).s(" built ").s(build::kBuildDate)
      .s(" protocol ").i(proto::kVersion).send();
  TextLine().s("info board ").s(board::kName).s(" f_pwm ").i(static_cast<std::int64_t>(board::f_pwm_Hz)).s(" Hz").send();
  TextLine().s("info design ").s(drive::design_text(a.drive.cfg.design)).s(" angle ")
      .s(a.drive.cfg.angle == AngleSource::sensor ? "true" : "estimated").s(" motor ").s(motor::kName).send();
  for (std::uint8_t k = 0U; k < drive::kShippedTableCount; ++k) {
    const ctl::GainTable* const p = drive::shipped_table(static_cast<drive::ShippedTable>(k));
    if (p == nullptr) continue;  // a design this image does not carry
    const ctl::GainTable& t = *p;
    TextLine l;
    l.s("info table ").s(t.header.design_name).s(" crc32 ");
    hex32(l, t.header.crc32).s(" grid ").i(t.header.grid_points).s(" entries ").i(t.header.entry_count)
        .s(a.tables_ok ? " boot check passed" : " boot check FAILED").send();
  }
  TextLine::say("ok info");
  return true;
}

}  // namespace hinf::app
