// Named run-time parameters (params.h). MAIN LOOP only.
#include "app/params.h"

#include "app/decimal.h"
#include "app/executor.h"
#include "app/frames.h"
#include "app/protect.h"
#include "app/text_line.h"
#include "board/board_config.h"
#include "drive/protections.h"
#include "proto/messages.h"
#include "units/per_unit.h"

namespace hinf::app::params {
namespace {

enum Id : std::uint16_t {
  kSpeedMax = 1U,
  kAccelMax = 2U,
  kJerkMax = 3U,
  kTelemetryRate = 4U,
  kDeadtimeComp = 5U,
  kDeadzoneComp = 6U,
  kKeepalive = 7U,
  kCurrentMax = 8U,
  kOvercurrentTrip = 9U,
  kBusMax = 10U,
  kBusMin = 11U,
  kBusLiveCheck = 12U,
};

constexpr std::int32_t counts(double v, int decimals) {
  double s = v;
  for (int k = 0; k < decimals; ++k) s *= 10.0;
  return static_cast<std::int32_t>(s + 0.5);  // COMPILE TIME ONLY (board constants, >= 0)
}
constexpr std::int32_t kF = static_cast<std::int32_t>(pu::kPwmPeriodsPerSecond);
// telemetry: at most one frame per kMinTelemetryDecimation periods (1000.0 Hz at 20 kHz)
constexpr std::int32_t kMaxRate_dHz = kF * 10 / proto::kMinTelemetryDecimation;

// the board file's protection.speed_max_rpm in 0.1 rad/s: the parameter's power-on value and its maximum
constexpr std::int32_t kSpeedMaxBoard_drad = static_cast<std::int32_t>(board::speed_max_rpm * 6.283185307179586 / 60.0 * 10.0);

constexpr Def kTable[] = {
    {kSpeedMax, "speed_max", "rad/s", 1U, 0U, 10, kSpeedMaxBoard_drad, kSpeedMaxBoard_drad,
     "largest |speed| a speed command or constant reference may ask (mechanical; at most the board's protection.speed_max_rpm)"},
    {kAccelMax, "accel_max", "rad/s^2", 1U, kIdleOnly, 1, 5242870, 10000, "acceleration limit of speed commands and constant references"},
    {kJerkMax, "jerk_max", "rad/s^3", 0U, kIdleOnly, 1, 8388607, 100000, "jerk limit of speed commands and constant references"},
    {kTelemetryRate, "telemetry_rate", "Hz", 1U, 0U, 0, kMaxRate_dHz, 0,
     "framed telemetry frames per second (0 = off; applied as a whole number of PWM periods)"},
    {kDeadtimeComp, "deadtime_comp", "on/off", 0U, kOnOff | kIdleOnly, 0, 1, 1, "dead-time compensation (off only for an inverter without dead time)"},
    {kDeadzoneComp, "deadzone_comp", "V", 3U, kIdleOnly, 0, 2000, 0, "input dead-zone compensation per leg (0 = off)"},
    {kKeepalive, "keepalive_timeout", "s", 3U, 0U, 0, static_cast<std::int32_t>(kKeepaliveMax_ms), 0,
     "command_timeout fault when no command line arrives within it while active (0 = off)"},
    {kCurrentMax, "current_max", "A", 3U, kReadOnly, counts(board::i_max_A, 3), counts(board::i_max_A, 3),
     counts(board::i_max_A, 3), "current limit of the laws (board file; the ISR's constant)"},
    {kOvercurrentTrip, "overcurrent_trip", "A", 3U, kReadOnly, counts(drive::kSwOvercurrent_A, 3), counts(drive::kSwOvercurrent_A, 3),
     counts(drive::kSwOvercurrent_A, 3), "software overcurrent fault level (1.1 current_max)"},
    {kBusMax, "bus_voltage_max", "V", 1U, kReadOnly, counts(board::v_bus_max_V, 1), counts(board::v_bus_max_V, 1),
     counts(board::v_bus_max_V, 1), "bus_overvoltage fault level (board file)"},
    {kBusMin, "bus_voltage_min", "V", 1U, kReadOnly, counts(board::v_bus_min_V, 1), counts(board::v_bus_min_V, 1),
     counts(board::v_bus_min_V, 1), "bus_undervoltage fault level (board file)"},
    {kBusLiveCheck, "bus_live_check", "on/off", 0U, kOnOff | kIdleOnly, 0, 1, 0,
     "the bus channel must show its ADC noise in the offset calibration, else bus_sensor_stuck (on for a board known to be noisy)"},
};
constexpr std::size_t kCount = sizeof kTable / sizeof kTable[0];

constexpr std::size_t length(const char* t) {
  std::size_t n = 0U;
  while (t[n]) ++n;
  return n;
}
// names and units fit the framed param_info reply (NUL-padded fields); ids unique; defaults in range
constexpr bool table_ok() {
  for (std::size_t k = 0; k < kCount; ++k) {
    const Def& d = kTable[k];
    if (length(d.name) >= proto::kParamNameBytes || length(d.unit) >= proto::kParamUnitBytes) return false;
    if (d.def < d.min || d.def > d.max) return false;
    for (std::size_t j = 0; j < k; ++j) {
      if (kTable[j].id == d.id) return false;
    }
  }
  return kCount < 256U;
}
static_assert(table_ok(), "parameter table: names < 20 and units < 8 characters, unique ids, defaults in range");

// Round-to-nearest (half away from zero) of num / den, den > 0; |num| < 2^62.
std::int64_t div_round(std::int64_t num, std::int64_t den) {
  return num >= 0 ? (num + den / 2) / den : -((-num + den / 2) / den);
}

// volts (Q16) -> bus-ADC counts (Q16), as the console's deadzone_comp
constexpr ctl::Coef kVoltsToBusCounts = ctl::make_coef(1.0 / board::bus_V_per_count).c;

// Saved record: u16 format, u16 count, count x {u16 id, u16 0, i32 value}, little-endian.
constexpr std::uint16_t kFormat = 1U;
constexpr std::size_t kEntryBytes = 8U;
constexpr std::size_t kMaxRecord = 4U + kEntryBytes * kCount;

void put_u16(std::uint8_t* p, std::uint16_t v) { p[0] = static_cast<std::uint8_t>(v), p[1] = static_cast<std::uint8_t>(v >> 8U); }
void put_i32(std::uint8_t* p, std::int32_t v) {
  for (int k = 0; k < 4; ++k) p[k] = static_cast<std::uint8_t>(static_cast<std::uint32_t>(v) >> (8 * k));
}
std::uint16_t get_u16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | p[1] << 8U); }
std::int32_t get_i32(const std::uint8_t* p) {
  return static_cast<std::int32_t>(std::uint32_t{p[0]} | std::uint32_t{p[1]} << 8U | std::uint32_t{p[2]} << 16U | std::uint32_t{p[3]} << 24U);
}

int index_of_id(std::uint16_t id) {
  for (std::size_t k = 0; k < kCount; ++k) {
    if (kTable[k].id == id) return static_cast<int>(k);
  }
  return -1;
}

bool eq(const char* a, const char* b) {
  while (*a && *a == *b) ++a, ++b;
  return *a == *b;
}

TextLine& put_value(TextLine& l, const Def& d, std::int32_t v) {
  if (d.flags & kOnOff) return l.s(v ? "on" : "off");
  return put_scaled(l, v, d.decimals).s(" ").s(d.unit);
}
TextLine& put_range(TextLine& l, const Def& d) {
  if (d.flags & kOnOff) return l.s("on|off");
  l.s("[");
  put_scaled(l, d.min, d.decimals).s(", ");
  return put_scaled(l, d.max, d.decimals).s("] ").s(d.unit);
}

// Applies a value that passed the checks: the conversion into the firmware's setting.
// speed: Q15.16 rad/s = round(v 2^16 / 10); accel: Q19.12 = round(v 2^12 / 10); jerk: Q23.8 = v 2^8;
// telemetry: decimation = round(10 f_pwm / v), at least the minimum, at most 65535; deadzone: the
// console's conversion (mV -> Q16 V, rounded; then the bus scale); keepalive: ms.
void apply(App& a, const Def& d, std::int32_t v) {
  switch (d.id) {
    case kSpeedMax: a.speed_max_Q16 = static_cast<std::int32_t>(div_round(std::int64_t{v} << 16U, 10)); break;
    case kAccelMax: a.limits.a_max_Q12_radps2 = static_cast<std::int32_t>(div_round(std::int64_t{v} << 12U, 10)); break;
    case kJerkMax: a.limits.j_max_Q8_radps3 = static_cast<std::int32_t>(std::int64_t{v} << 8U); break;
    case kTelemetryRate: {
      std::int64_t dec = v == 0 ? 0 : div_round(std::int64_t{kF} * 10, v);
      if (v != 0 && dec < proto::kMinTelemetryDecimation) dec = proto::kMinTelemetryDecimation;
      if (dec > 65535) dec = 65535;
      frames_set_decimation(static_cast<std::uint16_t>(dec));
      break;
    }
    case kDeadtimeComp: a.drive.cfg.deadtime_comp = v != 0; break;
    case kDeadzoneComp: {
      const auto dz_Q16 = static_cast<std::int32_t>(div_round(std::int64_t{v} << 16U, 1000));
      a.drive.cfg.deadzone_Q16_counts = ctl::apply(dz_Q16, kVoltsToBusCounts);
      a.deadzone_mV = v;
      break;
    }
    case kKeepalive: protect_set_keepalive(static_cast<std::uint32_t>(v)); break;
    case kBusLiveCheck: protect_set_bus_live_check(v != 0); break;
    default: break;  // read-only
  }
}

}  // namespace

std::size_t count() { return kCount; }
const Def& def(std::size_t k) { return kTable[k < kCount ? k : 0U]; }

int find(const char* name) {
  for (std::size_t k = 0; k < kCount; ++k) {
    if (eq(kTable[k].name, name)) return static_cast<int>(k);
  }
  return -1;
}

std::int32_t get(const App& a, std::size_t k) {
  const Def& d = def(k);
  switch (d.id) {
    case kSpeedMax: return static_cast<std::int32_t>(div_round(std::int64_t{a.speed_max_Q16} * 10, 65536));
    case kAccelMax: return static_cast<std::int32_t>(div_round(std::int64_t{a.limits.a_max_Q12_radps2} * 10, 4096));
    case kJerkMax: return static_cast<std::int32_t>(div_round(a.limits.j_max_Q8_radps3, 256));
    case kTelemetryRate: {
      const std::int64_t dec = a.frames.decimation.load(std::memory_order_relaxed);
      return dec == 0 ? 0 : static_cast<std::int32_t>(div_round(std::int64_t{kF} * 10, dec));
    }
    case kDeadtimeComp: return a.drive.cfg.deadtime_comp ? 1 : 0;
    case kDeadzoneComp: return a.deadzone_mV;
    case kKeepalive: return static_cast<std::int32_t>(protect_keepalive_ms());
    case kBusLiveCheck: return protect_bus_live_check() ? 1 : 0;
    default: return d.def;  // read-only: the build's value
  }
}

SetStatus set(App& a, std::size_t k, std::int32_t v) {
  if (k >= kCount) return SetStatus::out_of_range;
  const Def& d = kTable[k];
  if (d.flags & kReadOnly) return SetStatus::read_only;
  if (v < d.min || v > d.max) return SetStatus::out_of_range;
  if ((d.flags & kIdleOnly) && !configurable(a)) return SetStatus::busy;
  apply(a, d, v);
  return SetStatus::ok;
}

nv::Status save(const App& a, nv::Found& written) {
  std::uint8_t rec[kMaxRecord];
  std::uint16_t n = 0U;
  for (std::size_t k = 0; k < kCount; ++k) {
    if (kTable[k].flags & kReadOnly) continue;
    std::uint8_t* e = rec + 4U + kEntryBytes * n++;
    put_u16(e, kTable[k].id);
    put_u16(e + 2, 0U);
    put_i32(e + 4, get(a, k));
  }
  put_u16(rec, kFormat);
  put_u16(rec + 2, n);
  const nv::Status st = nv::save(kRegion, rec, 4U + kEntryBytes * n);
  if (st == nv::Status::ok) nv::find(kRegion, written);
  return st;
}

void load_at_boot(App& a) {
  nv::Found f;
  const nv::Status st = nv::find(kRegion, f);
  if (st != nv::Status::ok) {
    TextLine l;
    l.s("params: no valid saved parameters (");
    if (st == nv::Status::ok || st == nv::Status::empty) {
      l.s("copy 0 ").s(nv::copy_state_text(f.state[0])).s(", copy 1 ").s(nv::copy_state_text(f.state[1]));
    } else {
      l.s(nv::status_text(st));
    }
    return l.s("); defaults in force").send();
  }
  std::uint8_t rec[kMaxRecord];
  if (f.length < 4U || f.length > sizeof rec || nv::read(kRegion, f, 0U, rec, f.length) != nv::Status::ok ||
      get_u16(rec) != kFormat || 4U + kEntryBytes * get_u16(rec + 2) != f.length) {
    return TextLine().s("params: saved record (seq ").i(f.seq).s(") has an unknown layout; defaults in force").send();
  }
  const std::uint16_t n = get_u16(rec + 2);
  std::uint16_t taken = 0U;
  for (std::uint16_t e = 0U; e < n; ++e) {
    const std::uint8_t* p = rec + 4U + kEntryBytes * e;
    const int k = index_of_id(get_u16(p));
    const std::int32_t v = get_i32(p + 4);
    if (k < 0) {
      TextLine().s("params: saved parameter id ").i(get_u16(p)).s(" is unknown to this firmware; ignored").send();
      continue;
    }
    const Def& d = kTable[k];
    if ((d.flags & kReadOnly) || v < d.min || v > d.max) {
      TextLine l;
      l.s("params: saved ").s(d.name).s(" = ").i(v).s(" outside ");
      put_range(l, d).s("; default kept").send();
      continue;
    }
    apply(a, d, v);
    ++taken;
  }
  TextLine().s("params: ").i(taken).s(" saved parameters loaded (flash copy ").i(f.copy).s(", seq ").i(f.seq).s(")").send();
}

bool command(App& a, char* const* tok, int nt) {
  const char* c = tok[0];
  if (eq(c, "params")) {
    for (std::size_t k = 0; k < kCount; ++k) {
      const Def& d = kTable[k];
      TextLine l;
      l.s("param ").s(d.name).s(" = ");
      put_value(l, d, get(a, k)).s("  range ");
      put_range(l, d).s("  default ");
      put_value(l, d, d.def);
      if (d.flags & kReadOnly) l.s("  read-only");
      if (d.flags & kIdleOnly) l.s("  idle-only");
      l.s("  # ").s(d.what).send();
    }
    TextLine().s("ok params ").i(static_cast<std::int64_t>(kCount)).send();
    return true;
  }
  if (eq(c, "get")) {
    const int k = nt == 2 ? find(tok[1]) : -1;
    if (nt != 2) return TextLine::say("err get: expected 'get NAME' (names: 'params')"), true;
    if (k < 0) return TextLine().s("err get: unknown parameter '").s(tok[1]).s("' (names: 'params')").send(), true;
    TextLine l;
    l.s("ok get ").s(kTable[k].name).s(" ");
    put_value(l, kTable[k], get(a, static_cast<std::size_t>(k))).send();
    return true;
  }
  if (eq(c, "set")) {
    if (nt != 3) return TextLine::say("err set: expected 'set NAME VALUE' (names: 'params')"), true;
    const int k = find(tok[1]);
    if (k < 0) return TextLine().s("err set: unknown parameter '").s(tok[1]).s("' (names: 'params')").send(), true;
    const Def& d = kTable[k];
    std::int32_t v = 0;
    bool parsed = false;
    if (d.flags & kOnOff) {
      parsed = eq(tok[2], "on") || eq(tok[2], "off") || eq(tok[2], "1") || eq(tok[2], "0");
      v = eq(tok[2], "on") || eq(tok[2], "1") ? 1 : 0;
    } else {
      Dec x;
      parsed = parse_dec(tok[2], x) && to_scaled(x, d.decimals, d.min, d.max, v);
    }
    if (d.flags & kReadOnly) {
      TextLine l;
      l.s("err set ").s(d.name).s(": read-only (");
      put_value(l, d, d.def).s(", fixed by the build)").send();
      return true;
    }
    if (!parsed) {
      TextLine l;
      l.s("err set ").s(d.name).s(": '").s(tok[2]).s("' is not in ");
      put_range(l, d).send();
      return true;
    }
    if (set(a, static_cast<std::size_t>(k), v) == SetStatus::busy) {
      TextLine().s("err set ").s(d.name).s(": drive is ").s(drive::state_text(published_state(a))).s("; send 'stop' first").send();
      return true;
    }
    TextLine l;
    l.s("ok set ").s(d.name).s(" ");
    put_value(l, d, get(a, static_cast<std::size_t>(k))).send();
    return true;
  }
  if (eq(c, "save")) {
    if (nt != 1) return TextLine::say("err save: takes no argument"), true;
    if (published_state(a) != DriveState::idle) {
      TextLine().s("err save: drive is ").s(drive::state_text(published_state(a))).s(" (flash writes only while idle; send 'stop' first)").send();
      return true;
    }
    nv::Found f;
    const nv::Status st = save(a, f);
    if (st != nv::Status::ok) return TextLine().s("err save: ").s(nv::status_text(st)).s("; the previous record is kept").send(), true;
    TextLine().s("ok save (flash copy ").i(f.copy).s(", seq ").i(f.seq).s(", ").i(f.length).s(" bytes)").send();
    return true;
  }
  return false;
}

}  // namespace hinf::app::params
