// inverter.csv (see inverter_record.h).
#include "inverter_record.h"

#include <charconv>
#include <cmath>
#include <filesystem>

#include "sim/config.h"

namespace hinf::sim {

namespace fs = std::filesystem;

InverterRecord::InverterRecord(const std::string& out_dir) {
  fs::create_directories(out_dir);
  const fs::path f = fs::path(out_dir) / "inverter.csv";
  csv_.open(f);
  if (!csv_) throw ConfigError("--inverter-record: cannot write " + f.string());
  csv_ << "t_s,gates_on,v_bus_V";
  for (const char* x : {"a", "b", "c"}) {
    csv_ << ",compare_" << x << ",v_" << x << "_V,dv_" << x << "_V,i_" << x << "_off_high_A,i_" << x << "_off_low_A,i_" << x
         << "_mid_A";
  }
  csv_ << "\n";
}

void InverterRecord::period(const Emulator& emu) {
  if (emu.interval_records() == seen_) return;
  seen_ = emu.interval_records();
  const Emulator::ActionInterval& r = emu.last_interval();
  double row[3 + 18];
  int n = 0;
  row[n++] = r.t_start_s;
  row[n++] = r.gates_on ? 1.0 : 0.0;
  row[n++] = r.v_bus_V;
  for (int k = 0; k < 3; ++k) {
    row[n++] = r.compare[k];
    row[n++] = r.v_leg_avg_V[k];
    row[n++] = r.v_leg_avg_V[k] - r.v_bus_V * r.compare[k] / emu.arr();
    row[n++] = r.i_off_high_A[k];
    row[n++] = r.i_off_low_A[k];
    row[n++] = r.i_mid_A[k];
  }
  char buf[32 * 21];
  char* p = buf;
  for (int c = 0; c < n; ++c) {
    if (c) *p++ = ',';
    if (std::isfinite(row[c])) {
      p = std::to_chars(p, buf + sizeof buf, row[c]).ptr;  // double: the record is for analysis at the mV / uA level
    } else {
      *p++ = 'n', *p++ = 'a', *p++ = 'n';
    }
  }
  *p++ = '\n';
  csv_.write(buf, p - buf);
}

}  // namespace hinf::sim
