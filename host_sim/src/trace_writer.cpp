// trace.csv (see trace_writer.h).
#include "trace_writer.h"

#include <charconv>
#include <filesystem>

namespace hinf::sim {

namespace fs = std::filesystem;

namespace {
double wrap_pi(double a) {
  a = std::fmod(a + M_PI, 2 * M_PI);
  if (a < 0) a += 2 * M_PI;
  return a - M_PI;
}
}  // namespace

TraceWriter::TraceWriter(const std::string& out_dir, int decimation, const Motor& mo)
    : decimation_(static_cast<std::uint64_t>(decimation)), R0_ohm_(mo.R_ohm), L0_H_(mo.L_H), F0_Nms_(mo.F_Nms) {
  fs::create_directories(out_dir);
  const fs::path f = fs::path(out_dir) / "trace.csv";
  csv_.open(f);
  if (!csv_) throw ConfigError("--out: cannot write " + f.string());
  for (std::size_t c = 0; c < kTraceColumnCount; ++c) csv_ << (c ? "," : "") << kTraceColumns[c];
  csv_ << "\n";
}

void TraceWriter::row(const PeriodSignals& s, const Emulator& emu) {
  const PlantState& x = emu.state();
  const auto i = emu.i_abc_A();
  const PeriodInputs& pin = emu.current_inputs();
  const hal::host::Registers& regs = hal::host::regs();
  // a firmware probe in its unit times `scale`, NaN when the firmware does not publish it
  auto probe = [](hal::Probe p, double scale) { return probe_written(p) ? probe_value(p) * scale : NAN; };
  // in the order of kTraceColumns
  const double row[] = {s.t_s,
                        x.omega_rad_s * kRpmPerRadPerS,
                        s.ref.omega_rad_s * kRpmPerRadPerS,
                        probe(hal::Probe::omega_ref_mrad_s, 1e-3 * kRpmPerRadPerS),
                        s.speed_err_rpm,
                        probe(hal::Probe::omega_hat_mrad_s, 1e-3 * kRpmPerRadPerS),
                        i[0],
                        i[1],
                        i[2],
                        x.i_alpha_A,
                        x.i_beta_A,
                        s.i_d_A,
                        s.i_q_A,
                        s.i_ref_A,
                        s.i_q_A - s.i_ref_A,
                        wrap_pi(emu.theta_e_rad()),
                        s.have_theta_hat ? wrap_pi(s.theta_hat_rad) : NAN,
                        s.angle_err_rad,
                        emu.v_alpha_avg_V(),
                        emu.v_beta_avg_V(),
                        probe(hal::Probe::v_d_mV, 1e-3),
                        probe(hal::Probe::v_q_mV, 1e-3),
                        x.v_bus_V,
                        pin.load_Nm,
                        R0_ohm_ * pin.R_scale,
                        L0_H_ * pin.L_scale,
                        F0_Nms_ * pin.F_scale,
                        regs.moe ? 1.0 : 0.0,
                        probe(hal::Probe::user1, 1.0),
                        s.r_hat_ohm,
                        s.l_hat_H};
  static_assert(sizeof row / sizeof row[0] == kTraceColumnCount, "one value per trace column");
  // std::to_chars: shortest round-trip text, much faster than iostream formatting
  char buf[64 * kTraceColumnCount];
  char* p = buf;
  for (std::size_t c = 0; c < kTraceColumnCount; ++c) {
    if (c) *p++ = ',';
    if (std::isfinite(row[c])) {
      p = std::to_chars(p, buf + sizeof buf, static_cast<float>(row[c])).ptr;
    } else {
      *p++ = 'n', *p++ = 'a', *p++ = 'n';
    }
  }
  *p++ = '\n';
  csv_.write(buf, p - buf);
}

}  // namespace hinf::sim
