// Main loop of the firmware application: the ASCII command protocol on the HAL byte stream, the
// speed-command planner handover and event reports. NOT interrupt context.
//
// Protocol (one command per line, replies "ok ..." or "err <command>: <why>"; the emulator's
// `hil` speaks it). The framed binary protocol (frames.cpp, firmware/proto/README.md) shares the
// stream: a 0x00 byte starts a frame; a line holding a non-text byte is dropped (counted and
// answered "err line dropped: ...").
// Numbers are decimals with an optional exponent (parsed to integers: no floating point in the
// firmware).
//   id                                   -> ok id hinf-fw <design> ...
//   motor R_ohm L_H phi_Wb p J_kgm2 F_Nms KT_NmPerA
//                                        checks the values against the compiled-in motor file
//                                        (12 significant digits); "err motor: ..." if different
//   design pi|paper|paper_without_hinf|robust   control law of RUN (drive/state.h: Design); a gain table
//                                        failing its boot check faults the drive (table_check).
//                                        pi sets the angle source `true`, robust `estimated`
//   angle true|estimated                 encoder angle, or the law's estimate (pi: true only,
//                                        robust: estimated only, paper: both)
//   deadtime_comp on|off                 dead-time compensation (off: an inverter without dead time)
//   safe_state gates_off|active_short    safe state of a non-current fault (power-on: the board file's; idle only)
//   deadzone_comp <V>                    input dead-zone inverse, 0 (off) .. 2 V
//   ref paper31 rpm|rad_s [scale]        the paper's (31), C^2-blended, in the stated unit
//   ref constant rpm|rad_s <value>       jerk-limited ramp from 0 to value when RUN starts (0.3 s)
//   ref zero
//   limits <a_max rad/s^2> <j_max rad/s^3>   limits of constant / speed commands
//   speed rpm|rad_s <value>              while running: a new jerk-limited move from the current
//                                        reference; otherwise the same as `ref constant`
//   identify <pole_pairs>                measures R, Ld, Lq, phi, J, F of the connected motor (idle
//                                        only; app/identify.h): progress `identify: ...`, results
//                                        `identify result <key> <value> +- <u>`, `ok identify done`
//   run | stop | clear | status        clear: only when the fault's cause is gone (app/protect.h)
//   keepalive <ms> | ping                protections (app/protect.cpp)
//   inject table_bitflip <w> <b>         test builds only (app/test_commands.h)
//   params | get NAME | set NAME VALUE | save   named parameters in SI units, saved to flash
//                                        (app/params.h; save: idle only)
//   info | help                          what is on the board; the commands (app/info.h)
// Configuration commands (motor, design, angle, deadtime_comp, deadzone_comp, ref, limits) are
// accepted only while the drive is idle or in fault.
#include <cstddef>
#include <cstdint>

#include "app/app_state.h"
#include "app/decimal.h"
#include "app/executor.h"  // shared with the framed protocol (frames.cpp)
#include "app/frames.h"
#include "app/info.h"
#include "app/params.h"
#include "app/identify.h"
#include "app/protect.h"
#include "app/test_commands.h"
#include "app/text_line.h"
#include "control/feedforward.h"
#include "drive/image.h"
#include "hal/hal.h"
#include "motor/motor_config.h"

namespace hinf::app {
namespace {

namespace hal = hinf::hal;

// ---- small text helpers (no heap, no stdio) ----
using Out = TextLine;  // app/text_line.h

bool eq(const char* a, const char* b) {
  while (*a && *a == *b) ++a, ++b;
  return *a == *b;
}

// 12 significant digits: mant in [1e11, 1e12), exp adjusted (0 stays 0).
Dec sig12(Dec d) {
  while (d.mant >= 1000000000000LL) {
    d.mant = (d.mant + 5) / 10;
    ++d.exp;
  }
  while (d.mant && d.mant < 100000000000LL) {
    d.mant *= 10;
    --d.exp;
  }
  return d;
}
// Compile-time: a positive double to 12 significant digits (COMPILE TIME ONLY).
constexpr Dec sig12_of(double v) {
  Dec d{};
  int e = 0;
  while (v >= 1e12) v /= 10.0, ++e;
  while (v < 1e11) v *= 10.0, --e;
  d.mant = static_cast<std::int64_t>(v + 0.5);
  d.exp = e;
  return d;
}
constexpr Dec kMotor12[7] = {sig12_of(motor::R_ohm),  sig12_of(motor::L_H),    sig12_of(motor::phi_Wb),
                             sig12_of(motor::pole_pairs), sig12_of(motor::J_kgm2), sig12_of(motor::F_Nms),
                             sig12_of(motor::KT_NmPerA)};
constexpr const char* kMotorKeys[7] = {"R_ohm", "L_H", "phi_Wb", "pole_pairs", "J_kgm2", "F_Nms", "KT_NmPerA"};

// volts (any Q16 value) -> bus-ADC counts (same Q16): 1 / bus_V_per_count.
constexpr ctl::Coef kVoltsToBusCounts = ctl::make_coef(1.0 / board::bus_V_per_count).c;
static_assert(ctl::make_coef(1.0 / board::bus_V_per_count).ok, "bus scale fits");
// rpm -> rad/s in Q2.30.
constexpr std::int64_t kRpmToRadpsQ30 = static_cast<std::int64_t>(6.283185307179586476925286766559 / 60.0 * 1073741824.0 + 0.5);

// Speed value token in a unit -> Q16 rad/s.
bool parse_speed(const char* unit, const char* tok, std::int32_t& w_Q16) {
  Dec d;
  std::int64_t v = 0;
  if (!parse_dec(tok, d) || !to_fixed(d, 16U, std::int64_t{100000} << 16, v)) return false;
  if (eq(unit, "rpm")) {
    v = (v * kRpmToRadpsQ30 + (std::int64_t{1} << 29)) >> 30;
  } else if (!eq(unit, "rad_s")) {
    return false;
  }
  if (v > 2147483647 || v < -2147483647) return false;
  w_Q16 = static_cast<std::int32_t>(v);
  return true;
}

void err_busy(const char* cmd, const App& a) {
  Out().s("err ").s(cmd).s(": drive is ").s(drive::state_text(published_state(a))).s("; send 'stop' first").send();
}

void err_speed_max(const char* cmd, const App& a) {
  TextLine l;
  l.s("err ").s(cmd).s(": |speed| above speed_max = ");
  const int k = params::find("speed_max");
  put_scaled(l, params::get(a, static_cast<std::size_t>(k)), params::def(static_cast<std::size_t>(k)).decimals).s(" rad/s ('set speed_max ...')").send();
}

void command(char* line) {
  App& a = app();
  drive::Config& cfg = a.drive.cfg;
  // split into at most 9 tokens
  char* tok[9] = {};
  int nt = 0;
  for (char* p = line; *p && nt < 9;) {
    while (*p == ' ' || *p == '\t' || *p == '\r') *p++ = '\0';
    if (!*p) break;
    tok[nt++] = p;
    while (*p && *p != ' ' && *p != '\t' && *p != '\r') ++p;
  }
  if (nt == 0) return;
  protect_note_command();  // keep-alive timer (protect.cpp)
  const char* c = tok[0];
  if (eq(c, "id")) {
    Out().s("ok id hinf-fw ").s(drive::design_text(cfg.design)).s(" angle ").s(cfg.angle == AngleSource::sensor ? "true" : "estimated")
        .s(" (fixed point; compiled-in motor ").s(motor::kName).s("; paper tables: L = 359 mH)").send();
  } else if (eq(c, "motor")) {
    if (nt != 8) return Out::say("err motor: expected 7 values (R_ohm L_H phi_Wb pole_pairs J_kgm2 F_Nms KT_NmPerA)");
    for (int k = 0; k < 7; ++k) {
      Dec v;
      if (!parse_dec(tok[k + 1], v)) return Out().s("err motor: ").s(kMotorKeys[k]).s(": not a number").send();
      const Dec got = sig12(v), want = kMotor12[k];
      const std::int64_t diff = got.mant - want.mant;
      if (v.neg || got.exp != want.exp || diff > 2 || diff < -2) {
        return Out().s("err motor: ").s(kMotorKeys[k]).s(" differs from the compiled-in motor '").s(motor::kName)
            .s("' (rebuild with -DHINF_MOTOR=<file>)").send();
      }
    }
    Out().s("ok motor (matches the compiled-in motor '").s(motor::kName).s("')").send();
  } else if (eq(c, "design")) {
    if (nt != 2) return Out::say("err design: expected pi|paper|robust|robust_adapt");
    if (!configurable(a)) return err_busy(c, a);
    Design des = Design::pi;
    if (eq(tok[1], "pi")) {
      des = Design::pi;
    } else if (eq(tok[1], "paper") || eq(tok[1], "paper_without_hinf")) {
      des = eq(tok[1], "paper") ? Design::paper : Design::paper_without_hinf;
    } else if (eq(tok[1], "robust")) {
      des = Design::robust;
    } else if (eq(tok[1], "robust_adapt")) {
      des = Design::robust_adapt;
    } else {
      return Out().s("err design ").s(tok[1]).s(": unknown design (available: pi, paper, paper_without_hinf, robust, robust_adapt)").send();
    }
    if (!drive::in_image(des))
      return Out().s("err design ").s(tok[1]).s(": not in this image (its designs: ").s(image::kDesignList).s(")").send();
    // the angle source stays valid: pi needs the encoder, robust is sensorless
    if (des == Design::pi && !hal::position_sensor_present())
      return Out::say("err design pi: needs a position sensor, and this hardware has none (use robust)");
    if (des == Design::pi) cfg.angle = AngleSource::sensor;
    if (des == Design::robust || des == Design::robust_adapt) cfg.angle = AngleSource::estimated;
    cfg.design = des;
    Out().s("ok design ").s(drive::design_text(des)).s(" angle ").s(cfg.angle == AngleSource::sensor ? "true" : "estimated").send();
  } else if (eq(c, "safe_state")) {
    // idle only: the ISR reads it in fault (drive/sequencer.h state_fault)
    if (nt != 2 || (!eq(tok[1], "gates_off") && !eq(tok[1], "active_short"))) return Out::say("err safe_state: expected gates_off|active_short");
    if (published_state(a) != DriveState::idle) return Out().s("err safe_state: drive is ").s(drive::state_text(published_state(a))).s("; only while idle").send();
    cfg.active_short = eq(tok[1], "active_short");
    Out().s("ok safe_state ").s(cfg.active_short ? "active_short" : "gates_off").send();
  } else if (eq(c, "deadtime_comp")) {
    if (nt != 2 || (!eq(tok[1], "on") && !eq(tok[1], "off"))) return Out::say("err deadtime_comp: expected on|off");
    if (!configurable(a)) return err_busy(c, a);
    cfg.deadtime_comp = eq(tok[1], "on");
    Out().s("ok deadtime_comp ").s(cfg.deadtime_comp ? "on" : "off").send();
  } else if (eq(c, "deadzone_comp")) {
    // dz in V (0 .. 2) -> bus-ADC counts, Q16: round(dz 2^16) * (1 / bus_V_per_count)
    Dec v;
    std::int64_t dz_Q16 = 0;
    if (nt != 2 || !parse_dec(tok[1], v) || v.neg || !to_fixed(v, 16U, std::int64_t{2} << 16U, dz_Q16))
      return Out::say("err deadzone_comp: expected a voltage in V, 0 (off) .. 2");
    if (!configurable(a)) return err_busy(c, a);
    cfg.deadzone_Q16_counts = ctl::apply(static_cast<std::int32_t>(dz_Q16), kVoltsToBusCounts);
    a.deadzone_mV = static_cast<std::int32_t>((dz_Q16 * 1000 + (1 << 15)) >> 16U);
    Out().s("ok deadzone_comp ").i(a.deadzone_mV).s(" mV").send();
  } else if (eq(c, "angle")) {
    if (nt != 2) return Out::say("err angle: expected true|estimated");
    if (!configurable(a)) return err_busy(c, a);
    if (eq(tok[1], "true")) {
      if (!hal::position_sensor_present()) return Out::say("err angle true: this hardware has no position sensor");
      if (cfg.design == Design::robust_adapt)
        return Out::say("err angle true: design robust_adapt is sensorless (its frame is its own estimate; use paper or pi with the encoder)");
      if (cfg.design == Design::robust)
        return Out::say("err angle true: design robust is sensorless (its frame is its own estimate; use paper or pi with the encoder)");
      cfg.angle = AngleSource::sensor;
      Out::say("ok angle true");
    } else if (eq(tok[1], "estimated")) {
      if (cfg.design == Design::pi)
        return Out::say("err angle estimated: design pi has no angle estimator (use paper or robust)");
      cfg.angle = AngleSource::estimated;
      Out::say("ok angle estimated");
    } else {
      Out().s("err angle ").s(tok[1]).s(": expected true|estimated").send();
    }
  } else if (eq(c, "ref")) {
    if (!configurable(a)) return err_busy(c, a);
    if (nt >= 2 && eq(tok[1], "zero") && nt == 2) {
      exec_ref_zero(a);
      return Out::say("ok ref zero");
    }
    if (nt < 3 || (!eq(tok[2], "rpm") && !eq(tok[2], "rad_s")))
      return Out::say("err ref: expected 'ref paper31|constant rpm|rad_s [value]' or 'ref zero'");
    if (eq(tok[1], "paper31")) {
      std::int64_t scale = std::int64_t{1} << 24;
      Dec v;
      if (nt >= 4 && (!parse_dec(tok[3], v) || !to_fixed(v, 24U, std::int64_t{127} << 24, scale)))
        return Out().s("err ref: scale '").s(tok[3]).s("' is not a number in [-127, 127]").send();
      if (exec_ref_paper31(a, eq(tok[2], "rpm"), static_cast<std::int32_t>(scale)) == ExecStatus::over_limit)
        return err_speed_max("ref paper31", a);
      Out().s("ok ref paper31 ").s(tok[2]).send();
    } else if (eq(tok[1], "constant")) {
      std::int32_t w = 0;
      if (nt != 4 || !parse_speed(tok[2], tok[3], w)) return Out::say("err ref constant: expected a speed value (|v| <= 1e5)");
      if (exec_ref_constant(a, w) == ExecStatus::over_limit) return err_speed_max("ref constant", a);
      Out().s("ok ref constant ").i(ctl::apply(w, ctl::make_coef(1000.0 / 65536.0).c)).s(" mrad/s").send();
    } else {
      Out().s("err ref ").s(tok[1]).s(": unknown profile (paper31, constant, zero)").send();
    }
  } else if (eq(c, "limits")) {
    if (!configurable(a)) return err_busy(c, a);
    Dec acc, j;
    std::int64_t aq = 0, jq = 0;
    if (nt != 3 || !parse_dec(tok[1], acc) || !parse_dec(tok[2], j) || acc.neg || j.neg || !to_fixed(acc, 12U, 2147483647, aq) ||
        !to_fixed(j, 8U, 2147483647, jq) || aq <= 0 || jq <= 0)
      return Out::say("err limits: expected a_max (0, 524287] rad/s^2 and j_max (0, 8388607] rad/s^3");
    exec_limits(a, ctl::RefLimits{static_cast<std::int32_t>(aq), static_cast<std::int32_t>(jq)});
    Out::say("ok limits");
  } else if (eq(c, "speed")) {
    std::int32_t w = 0;
    if (nt != 3 || !parse_speed(tok[1], tok[2], w)) return Out::say("err speed: expected 'speed rpm|rad_s <value>'");
    const ExecStatus st = exec_speed(a, w);
    if (st == ExecStatus::bad_state) return err_busy(c, a);
    if (st == ExecStatus::over_limit) return err_speed_max(c, a);
    if (st == ExecStatus::plan_failed) return Out::say("err speed: cannot plan the move (limits or range)");
    Out::say("ok speed");
  } else if (eq(c, "identify")) {
    Dec v;
    std::int64_t pp = 0;
    if (nt != 2 || !parse_dec(tok[1], v) || v.neg || !to_fixed(v, 0U, 1000, pp))
      return Out::say("err identify: expected 'identify <pole_pairs>' (1 .. 50)");
    const IdentStart st = identify_start(a, static_cast<int>(pp));
    if (st == IdentStart::bad_state) {
      if (identify_running()) return Out::say("err identify: an identification is running (send 'stop')");
      return err_busy(c, a);
    }
    if (st == IdentStart::bad_pole_pairs) return Out::say("err identify: pole pairs out of range (1 .. 50)");
    Out().s("ok identify started pole_pairs ").i(pp).s(" (").i(identify_steps()).s(" steps)").send();
  } else if (eq(c, "run")) {
    const ExecStatus st = exec_start(a);
    if (st == ExecStatus::bad_state) {
      const DriveState s = published_state(a);
      return Out().s("err run: drive is ").s(drive::state_text(s)).s(s == DriveState::fault ? " (send 'clear')" : "").send();
    }
    if (st == ExecStatus::plan_failed) return Out::say("err run: cannot plan the reference (limits or range)");
    if (st == ExecStatus::refused) {
      return Out().s("err run: ").s(protect_start_refusal(board::hardware_overcurrent, board::run_without_hardware_overcurrent)).send();
    }
    Out::say("ok run");
  } else if (eq(c, "stop")) {
    exec_stop(a);
    Out::say("ok stop");
  } else if (eq(c, "clear")) {
    // only when the cause is gone (bus back inside its window with hysteresis, ...: protect.cpp)
    if (const char* why = exec_clear(a)) return Out().s("err clear: ").s(why).send();
    Out::say("ok clear");
  } else if (eq(c, "status")) {
    const DriveState s = published_state(a);
    Out().s("ok status ").s(drive::state_text(s)).s(" fault ").s(drive::fault_text(static_cast<FaultCode>(a.drive.shared.fault.load()))).send();
  } else if (params::command(a, tok, nt)) {
    // params, get, set, save (params.cpp)
  } else if (info_command(a, tok, nt)) {
    // info, help (info.cpp)
  } else if (protect_command(tok, nt)) {
    // keepalive, ping (protect.cpp)
  } else if (test_command(tok, nt)) {
    // test-only commands: host and test builds only (test_commands.h)
  } else {
    Out().s("err unknown command '").s(c).s("'").send();
  }
}

char g_line[128];
std::size_t g_len = 0;
bool g_overflow = false;
bool g_binary = false;  // the line holds a byte that is not console text: dropped, never executed

void line_reset() { g_len = 0, g_overflow = false, g_binary = false; }
}  // namespace

void console_reset() { line_reset(); }

namespace {

// The console's line reader: one text byte.
void line_feed(char ch) {
  if (ch != '\n' && ch != '\t' && ch != '\r' && (ch < ' ' || ch > '~')) g_binary = true;
  if (ch != '\n') {
    if (g_len + 1 < sizeof g_line) {
      g_line[g_len++] = ch;
    } else {
      g_overflow = true;
    }
    return;
  }
  g_line[g_len] = '\0';
  if (g_binary) {  // never executed, but answered: no line is dropped without a word
    frames_count_binary_line();
    Out::say("err line dropped: it holds a byte that is not console text");
  } else if (g_overflow) {
    Out::say("err line too long (max 127 characters)");
  } else {
    command(g_line);
  }
  line_reset();
}

}  // namespace

// MAIN LOOP.
void poll_commands() {
  std::uint8_t buf[64];
  std::size_t n;
  // a partial frame whose sender went silent ends now, not at the next byte (proto/proto.h)
  if (const StreamByte e = frames_expire(hal::time_us()); e == StreamByte::text_recovered) {
    std::size_t m = 0;
    const std::uint8_t* t = frames_recovered(m);
    for (std::size_t j = 0; j < m; ++j) line_feed(static_cast<char>(t[j]));
  }
  while ((n = hal::stream_read(buf, sizeof buf)) > 0) {
    const std::uint32_t now_us = hal::time_us();
    for (std::size_t k = 0; k < n; ++k) {
      // the demultiplexing rule: proto/proto.h; bytes of a frame go to frames.cpp
      switch (frames_feed(buf[k], now_us)) {
        case StreamByte::text: break;
        case StreamByte::frame: continue;
        case StreamByte::line_discarded: line_reset(); continue;
        case StreamByte::binary_tail: g_binary = true; continue;
        case StreamByte::text_recovered: {
          std::size_t m = 0;
          const std::uint8_t* t = frames_recovered(m);
          for (std::size_t j = 0; j < m; ++j) line_feed(static_cast<char>(t[j]));
          break;
        }
      }
      line_feed(static_cast<char>(buf[k]));
    }
  }
}

// MAIN LOOP: fault reports (the ISR stored the code after the gates were off) and the
// speed-command handover.
void report_events() {
  App& a = app();
  const auto f = static_cast<FaultCode>(a.drive.shared.fault.load(std::memory_order_acquire));
  if (f != FaultCode::none && !a.fault_reported) {
    a.fault_reported = true;
    protect_report_fault(a.drive, f);  // "fault <text>; code=.. snapshot ..." (protect.cpp)
    frames_fault_event();
  } else if (f == FaultCode::none) {
    a.fault_reported = false;
    a.later_reported = 0U;
  }
  // faults found while in fault, in order ("fault later <text>; code=.. v_bus_mV=..")
  const std::uint8_t n_later = a.drive.shared.n_later.load(std::memory_order_acquire);
  for (; a.fault_reported && a.later_reported < n_later; ++a.later_reported) protect_report_later_fault(a.drive, a.later_reported);
  if (service_speed_command(a) != ctl::PlanStatus::kOk) Out::say("err speed: cannot plan the move (limits or range)");
  frames_background();  // framed protocol: telemetry frames, status replies
}

}  // namespace hinf::app
