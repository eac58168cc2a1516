// The firmware console seen from the runner (see firmware_console.h).
#include "firmware_console.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <sstream>

#include "period_signals.h"
#include "sim/fault_names.h"

namespace hinf::sim {

std::vector<std::string> setup_commands(const RunPlan& plan, const std::vector<std::string>& boot_commands) {
  const Scenario& sc = plan.sc;
  const Motor& mo = sc.motor;
  std::vector<std::string> c;
  std::ostringstream m;
  m << std::setprecision(12) << "motor " << mo.R_ohm << " " << mo.L_H << " " << mo.phi_Wb << " " << mo.pole_pairs << " "
    << mo.J_kgm2 << " " << mo.F_Nms << " " << mo.KT_NmPerA;
  c.push_back(m.str());
  c.push_back("design " + plan.design);
  c.push_back("angle " + plan.angle_source);
  // an inverter without dead time ([inverter] dead_time = false, validation): the firmware must
  // not compensate one (0.48 V per phase at 500 ns, 48 V)
  if (!sc.dead_time_enabled) c.push_back("deadtime_comp off");
  // a known input dead zone ([inverter] dead_zone_V, kind dead_zone): the firmware inverts it
  // (a backlash is a different nonlinearity: not compensated)
  if (sc.dead_zone_V > 0 && sc.dead_zone_kind == DeadZoneKind::dead_zone) {
    std::ostringstream z;
    z << std::setprecision(6) << "deadzone_comp " << sc.dead_zone_V;
    c.push_back(z.str());
  }
  if (sc.safe_state != "board") c.push_back("safe_state " + sc.safe_state);
  for (const std::string& p : sc.params) c.push_back("set " + p);
  c.push_back("id");  // after the configuration: the reply names the design and angle source in use
  const std::string unit = sc.ref_unit == SpeedUnit::rpm ? "rpm" : "rad_s";
  if (sc.ref_profile == RefProfile::paper31) {
    std::ostringstream r;
    r << std::setprecision(12) << "ref paper31 " << unit << " " << sc.ref_scale;
    c.push_back(r.str());
  } else if (sc.ref_profile == RefProfile::constant) {
    std::ostringstream r;
    r << std::setprecision(12) << "ref constant " << unit << " " << sc.ref_value * sc.ref_scale;
    c.push_back(r.str());
  } else if (sc.ref_profile == RefProfile::segments) {
    // one pair of limits for every ramp: the firmware takes `limits` only while idle
    const double u = rad_s_per_unit(sc.ref_unit);
    std::ostringstream l;
    l << std::setprecision(12) << "limits " << sc.accel_max * u << " " << sc.jerk_max * u;
    c.push_back(l.str());
    c.push_back("ref zero");  // the list starts at rest; each ramp is a `speed` command (SpeedCommands)
  } else {
    c.push_back("ref zero");
  }
  c.insert(c.end(), boot_commands.begin(), boot_commands.end());
  c.push_back("run");
  return c;
}

SpeedCommands::SpeedCommands(const Scenario& sc, double Ts_s) : file_(sc.file) {
  const std::string unit = sc.ref_unit == SpeedUnit::rpm ? "rpm" : "rad_s";
  const double u = rad_s_per_unit(sc.ref_unit);
  for (const RefMove& m : sc.moves) {
    const auto start = static_cast<std::int64_t>(std::llround(m.t0_s / Ts_s));
    std::ostringstream c;
    c << std::setprecision(12) << "speed " << unit << " " << m.w1_rad_s / u;
    const std::int64_t p = std::max<std::int64_t>(0, start - static_cast<std::int64_t>(kSpeedCommandDelayPeriods));
    cmds_.push_back({static_cast<std::uint64_t>(p), c.str(), m.line, m.t0_s});
  }
}

void SpeedCommands::send(double t_s, FirmwareConsole& console) {
  const Cmd& c = cmds_[next_++];
  // drive_state 3: the firmware application's RUN (app/drive.h), the only state that starts a move
  if (!(probe_written(hal::Probe::drive_state) && probe_value(hal::Probe::drive_state) == 3)) {
    std::ostringstream m;
    m << file_ << ":" << c.segment_line << ": [[segment]] ramp at t = " << c.t0_s << " s: the drive is not running at t = " << t_s
      << " s (drive_state " << (probe_written(hal::Probe::drive_state) ? probe_value(hal::Probe::drive_state) : -1)
      << "); the firmware starts a move only in RUN, after its offset calibration and alignment (0.3 s with hinf-fw): "
         "begin the list with a hold";
    throw SimError(m.str());
  }
  console.send(c.line);
}

void FirmwareConsole::send(const std::string& s) {
  auto& rx = hal::host::regs().rx;
  for (char ch : s) rx.push_back(static_cast<std::uint8_t>(ch));
  rx.push_back('\n');
}

// Frames of the framed protocol (0x00 ... 0x00, firmware/proto/proto.h) are not console lines.
void FirmwareConsole::drain() {
  auto& tx = hal::host::regs().tx;
  while (!tx.empty()) {
    const char c = static_cast<char>(tx.front());
    tx.pop_front();
    if (mirror_) mirror_->push_back(static_cast<std::uint8_t>(c));
    if (c == '\0' || in_frame_) {
      if (c != '\0') {
        frame_data_ = true;
      } else if (!in_frame_) {
        in_frame_ = true, frame_data_ = false, partial_.clear();
      } else if (frame_data_) {
        in_frame_ = false;
      }
      continue;
    }
    if (c == '\n') {
      lines_.push_back(partial_);
      partial_.clear();
    } else {
      partial_.push_back(c);
    }
  }
}

namespace {
// The fault name of a firmware `fault ...; code=<n> ...` line.
std::string fault_line_name(const std::string& l) {
  const std::size_t c = l.find("; code=");
  return c == std::string::npos ? std::string("(no code)") : fault_name(std::atoi(l.c_str() + c + 7));
}
}  // namespace

void FirmwareConsole::read_replies(double t, Metrics& mt, FaultInjector& inj) {
  drain();
  for (const std::string& l : lines_) {
    if (l.rfind("ok id ", 0) == 0) mt.controller = l.substr(6);
    if (l.rfind("fault", 0) == 0) mt.faults.push_back({t, "firmware: " + l, fault_line_name(l)});
    inj.on_line(l, t);
    if (l.rfind("err", 0) == 0) {
      // the motor line is informational: a firmware with the motor compiled in may refuse it
      if (l.rfind("err motor", 0) == 0 || l.rfind("err unknown", 0) == 0) continue;
      // the inverter-compensation commands are optional: a controller without them (the
      // stand-in) answers "unknown command" and runs uncompensated
      if ((l.rfind("err deadtime_comp", 0) == 0 || l.rfind("err deadzone_comp", 0) == 0) &&
          l.find("unknown command") != std::string::npos)
        continue;
      if (bridged_ && setup_done_) continue;
      throw SimError("the firmware application refused a command: " + l);
    }
  }
  lines_.clear();
}

}  // namespace hinf::sim
