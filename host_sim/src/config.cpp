// Board, motor and scenario files (TOML via toml++). Strict: unknown keys are errors.
#include <cmath>
#include <filesystem>
#include <limits>
#include <set>
#include <sstream>

#include <toml++/toml.h>

#include "board/board_config.h"
#include "sim/config.h"
#include "sim/fault_names.h"

namespace hinf::sim {
namespace {

namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A section of a TOML document with strict key checking and file:line error messages.
class Section {
 public:
  Section(std::string file, std::string name, const toml::table* t, int line)
      : file_(std::move(file)), name_(std::move(name)), t_(t), line_(line) {}

  [[noreturn]] void fail(const std::string& key, const std::string& msg, int line = -1) const {
    std::ostringstream os;
    os << file_ << ":" << (line > 0 ? line : line_) << ": key '" << (name_.empty() ? "" : name_ + ".") << key
       << "': " << msg;
    throw ConfigError(os.str());
  }
  bool present() const { return t_ != nullptr; }
  bool has(const std::string& k) const { return t_ && t_->contains(k); }
  int line_of(const std::string& k) const {
    if (!t_) return line_;
    const toml::node* n = t_->get(k);
    return n ? static_cast<int>(n->source().begin.line) : line_;
  }
  void allow(std::initializer_list<const char*> keys) const {
    if (!t_) return;
    std::set<std::string> ok(keys.begin(), keys.end());
    for (auto&& [k, v] : *t_) {
      if (!ok.count(std::string(k.str()))) {
        fail(std::string(k.str()), "unknown key (allowed: " + join(ok) + ")", static_cast<int>(k.source().begin.line));
      }
    }
  }
  double num(const std::string& k) const {
    if (!has(k)) fail(k, "missing (required)");
    const toml::node* n = t_->get(k);
    std::optional<double> v = n->is_integer() ? std::optional<double>(static_cast<double>(*n->value<std::int64_t>()))
                                              : n->value<double>();
    if (!v || n->is_boolean()) fail(k, "expected a number", line_of(k));
    if (!std::isfinite(*v)) fail(k, "must be finite", line_of(k));
    return *v;
  }
  double num(const std::string& k, double def) const { return has(k) ? num(k) : def; }
  double positive(const std::string& k) const {
    const double v = num(k);
    if (!(v > 0)) fail(k, "must be > 0 (got " + fmt(v) + ")", line_of(k));
    return v;
  }
  double nonneg(const std::string& k, double def) const {
    const double v = num(k, def);
    if (v < 0) fail(k, "must be >= 0 (got " + fmt(v) + ")", line_of(k));
    return v;
  }
  std::int64_t integer(const std::string& k) const {
    if (!has(k)) fail(k, "missing (required)");
    const toml::node* n = t_->get(k);
    if (!n->is_integer()) fail(k, "expected an integer", line_of(k));
    return *n->value<std::int64_t>();
  }
  std::int64_t integer(const std::string& k, std::int64_t def) const { return has(k) ? integer(k) : def; }
  std::string str(const std::string& k) const {
    if (!has(k)) fail(k, "missing (required)");
    const toml::node* n = t_->get(k);
    if (!n->is_string()) fail(k, "expected a string", line_of(k));
    return *n->value<std::string>();
  }
  std::string str(const std::string& k, const std::string& def) const { return has(k) ? str(k) : def; }
  // A string or a non-empty array of strings.
  std::vector<std::string> strings(const std::string& k) const {
    if (!has(k)) fail(k, "missing (required)");
    const toml::node* n = t_->get(k);
    if (n->is_string()) return {*n->value<std::string>()};
    const toml::array* a = n->as_array();
    std::vector<std::string> out;
    if (a) {
      for (const toml::node& e : *a) {
        if (!e.is_string()) fail(k, "expected a string or an array of strings", line_of(k));
        out.push_back(*e.value<std::string>());
      }
    }
    if (out.empty()) fail(k, "expected a string or a non-empty array of strings", line_of(k));
    return out;
  }
  bool boolean(const std::string& k, bool def) const {
    if (!has(k)) return def;
    const toml::node* n = t_->get(k);
    if (!n->is_boolean()) fail(k, "expected true or false", line_of(k));
    return *n->value<bool>();
  }
  template <typename E>
  E choice(const std::string& k, std::initializer_list<std::pair<const char*, E>> opts, E def) const {
    if (!has(k)) return def;
    const std::string v = str(k);
    std::string all;
    for (auto& o : opts) {
      if (v == o.first) return o.second;
      all += std::string(all.empty() ? "" : ", ") + o.first;
    }
    fail(k, "unknown value '" + v + "' (expected one of: " + all + ")", line_of(k));
  }
  const std::string& file() const { return file_; }
  static std::string fmt(double v) {
    std::ostringstream os;
    os << v;
    return os.str();
  }

 private:
  static std::string join(const std::set<std::string>& s) {
    std::string r;
    for (auto& x : s) r += (r.empty() ? "" : ", ") + x;
    return r;
  }
  std::string file_, name_;
  const toml::table* t_;
  int line_;
};

toml::table parse(const std::string& path, const std::string& what) {
  if (!fs::exists(path)) throw ConfigError(path + ": " + what + " file not found");
  try {
    return toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << path << ":" << e.source().begin.line << ": TOML syntax error: " << e.description();
    throw ConfigError(os.str());
  }
}

Section section(const std::string& file, const toml::table& doc, const std::string& name, bool required) {
  const toml::node* n = doc.get(name);
  if (!n) {
    if (required) throw ConfigError(file + ":1: missing section [" + name + "]");
    return Section(file, name, nullptr, 1);
  }
  if (!n->is_table()) throw ConfigError(file + ":" + std::to_string(n->source().begin.line) + ": '" + name + "' must be a table");
  return Section(file, name, n->as_table(), static_cast<int>(n->source().begin.line));
}

void allow_sections(const std::string& file, const toml::table& doc, std::initializer_list<const char*> names) {
  std::set<std::string> ok(names.begin(), names.end());
  for (auto&& [k, v] : doc) {
    if (!ok.count(std::string(k.str()))) {
      throw ConfigError(file + ":" + std::to_string(k.source().begin.line) + ": unknown section [" + std::string(k.str()) + "]");
    }
  }
}

// One [[fault]] entry: the keys allowed depend on the kind; every value is checked.
FaultSpec parse_fault(const Section& f, const Scenario& sc) {
  FaultSpec x;
  if (!f.has("kind")) f.fail("kind", "missing (required)");
  x.kind_name = f.str("kind");
  x.kind = f.choice<FaultKind>("kind",
                               {{"phase_short_to_bus", FaultKind::phase_short_to_bus}, {"open_phase", FaultKind::open_phase},
                                {"bus_sag", FaultKind::bus_sag}, {"bus_surge", FaultKind::bus_surge},
                                {"locked_rotor", FaultKind::locked_rotor}, {"load_step", FaultKind::load_step},
                                {"adc_stuck", FaultKind::adc_stuck}, {"adc_offset", FaultKind::adc_offset},
                                {"table_corrupt", FaultKind::table_corrupt}, {"main_loop_hang", FaultKind::main_loop_hang},
                                {"command_timeout", FaultKind::command_timeout}},
                               FaultKind::open_phase);
  x.line = f.line_of("kind");
  auto need_t = [&]() {
    if (!f.has("t_s")) f.fail("t_s", "missing (required for kind '" + x.kind_name + "')");
    x.t_s = f.nonneg("t_s", 0.0);
    if (x.t_s >= sc.duration_s) f.fail("t_s", "must be before the end of the run (scenario.duration_s)", f.line_of("t_s"));
  };
  auto phase = [&]() {
    if (!f.has("phase")) f.fail("phase", "missing (required: 'a', 'b' or 'c')");
    x.phase = f.choice<int>("phase", {{"a", 0}, {"b", 1}, {"c", 2}}, 0);
  };
  auto channel = [&]() {
    if (!f.has("channel")) f.fail("channel", "missing (required: 'i_a', 'i_b', 'i_c' or 'v_bus')");
    x.channel = f.choice<AdcChannel>("channel", {{"i_a", AdcChannel::i_a}, {"i_b", AdcChannel::i_b}, {"i_c", AdcChannel::i_c}, {"v_bus", AdcChannel::v_bus}},
                                     AdcChannel::i_a);
  };
  auto duration = [&]() { x.duration_s = f.nonneg("duration_s", 0.0); };
  const auto fs = static_cast<std::int64_t>(sc.board.adc_full_scale());
  switch (x.kind) {
    case FaultKind::phase_short_to_bus: {
      f.allow({"kind", "t_s", "phase", "rail", "r_short_ohm"});
      need_t();
      phase();
      if (!f.has("rail")) f.fail("rail", "missing (required: 'plus' or 'minus')");
      x.rail_plus = f.choice<bool>("rail", {{"plus", true}, {"minus", false}}, true);
      x.r_short_ohm = f.positive("r_short_ohm");
      // the model holds the terminal at the rail while its leg is off: valid for R_short << R
      if (x.r_short_ohm > 0.25 * sc.motor.R_ohm) {
        f.fail("r_short_ohm", "must be <= R_ohm / 4 of the motor (a small resistance: the model holds the terminal at the rail)",
               f.line_of("r_short_ohm"));
      }
      break;
    }
    case FaultKind::open_phase:
      f.allow({"kind", "t_s", "phase"});
      need_t();
      phase();
      break;
    case FaultKind::bus_sag:
    case FaultKind::bus_surge: {
      f.allow({"kind", "t_s", "value_V", "ramp_s", "duration_s"});
      need_t();
      x.value_V = f.positive("value_V");
      x.ramp_s = f.nonneg("ramp_s", 0.0);
      duration();
      const bool sag = x.kind == FaultKind::bus_sag;
      if (sag && !(x.value_V < sc.v_source_V)) f.fail("value_V", "a sag must go below the source voltage " + Section::fmt(sc.v_source_V) + " V", f.line_of("value_V"));
      if (!sag && !(x.value_V > sc.v_source_V)) f.fail("value_V", "a surge must go above the source voltage " + Section::fmt(sc.v_source_V) + " V", f.line_of("value_V"));
      const double v_fs = sc.board.adc_vref_V / sc.board.bus_divider;
      if (x.value_V > v_fs) f.fail("value_V", "above the bus sensing range " + Section::fmt(v_fs) + " V", f.line_of("value_V"));
      break;
    }
    case FaultKind::locked_rotor:
      f.allow({"kind", "t_s", "duration_s"});
      need_t();
      duration();
      break;
    case FaultKind::load_step:
      f.allow({"kind", "t_s", "value_Nm", "duration_s"});
      need_t();
      x.value_Nm = f.num("value_Nm");
      if (std::fabs(x.value_Nm) > 10) f.fail("value_Nm", "load torque above 10 N m is not physical for this drive", f.line_of("value_Nm"));
      duration();
      break;
    case FaultKind::adc_stuck:
    case FaultKind::adc_offset: {
      f.allow({"kind", "t_s", "channel", "counts"});
      need_t();
      channel();
      const std::int64_t c = f.integer("counts");
      if (x.kind == FaultKind::adc_stuck && (c < 0 || c > fs)) f.fail("counts", "must be 0.." + std::to_string(fs), f.line_of("counts"));
      if (x.kind == FaultKind::adc_offset && (c < -fs || c > fs)) f.fail("counts", "must be within +-" + std::to_string(fs), f.line_of("counts"));
      x.counts = static_cast<int>(c);
      break;
    }
    case FaultKind::table_corrupt: {
      f.allow({"kind", "header_word", "bit"});
      const std::int64_t w = f.integer("header_word", 3), b = f.integer("bit", 0);
      if (w < 0 || w > 3) f.fail("header_word", "must be 0..3 (format_version, sample_period_ns, flags, crc32)", f.line_of("header_word"));
      if (b < 0 || b > 31) f.fail("bit", "must be 0..31", f.line_of("bit"));
      x.header_word = static_cast<int>(w);
      x.bit = static_cast<int>(b);
      break;
    }
    case FaultKind::main_loop_hang:
      f.allow({"kind", "t_s"});
      need_t();
      break;
    case FaultKind::command_timeout: {
      f.allow({"kind", "t_s", "keepalive_ms"});
      need_t();
      const std::int64_t ms = f.integer("keepalive_ms");
      if (ms < 1 || ms > 60000) f.fail("keepalive_ms", "must be 1..60000", f.line_of("keepalive_ms"));
      x.keepalive_ms = static_cast<int>(ms);
      break;
    }
  }
  return x;
}

}  // namespace

std::uint16_t Board::arr_ticks() const { return static_cast<std::uint16_t>(std::lround(f_timer_Hz / (2.0 * f_pwm_Hz))); }
double Board::dead_time_ticks() const { return dead_time_ns * 1e-9 * f_timer_Hz; }
double Board::conversion_delay_ticks() const { return adc_conversion_delay_ns * 1e-9 * f_timer_Hz; }

Board load_board(const std::string& path) {
  const toml::table doc = parse(path, "board");
  allow_sections(path, doc, {"board", "timer", "adc", "current_sense", "bus_sense", "limits"});
  Board b;
  b.file = path;
  Section s = section(path, doc, "board", true);
  s.allow({"name"});
  b.name = s.str("name");
  Section t = section(path, doc, "timer", true);
  t.allow({"f_timer_Hz", "f_pwm_Hz", "dead_time_ns", "update_event"});
  b.f_timer_Hz = t.positive("f_timer_Hz");
  b.f_pwm_Hz = t.positive("f_pwm_Hz");
  b.dead_time_ns = t.nonneg("dead_time_ns", kNaN);
  {
    const std::string u = t.str("update_event");
    if (u != "peak" && u != "valley") t.fail("update_event", "must be \"peak\" or \"valley\"", t.line_of("update_event"));
    b.update_at_peak = u == "peak";
  }
  const double arr = b.f_timer_Hz / (2 * b.f_pwm_Hz);
  if (std::fabs(arr - std::round(arr)) > 1e-9 || arr < 16 || arr > 65535) {
    t.fail("f_pwm_Hz", "f_timer_Hz / (2 f_pwm_Hz) must be an integer auto-reload value in 16..65535", t.line_of("f_pwm_Hz"));
  }
  if (b.dead_time_ns * 1e-9 >= 0.05 / b.f_pwm_Hz) t.fail("dead_time_ns", "must be < 5 % of the PWM period", t.line_of("dead_time_ns"));
  Section a = section(path, doc, "adc", true);
  a.allow({"bits", "vref_V", "conversion_delay_ns"});
  b.adc_bits = static_cast<int>(a.integer("bits"));
  if (b.adc_bits < 8 || b.adc_bits > 16) a.fail("bits", "must be 8..16", a.line_of("bits"));
  b.adc_vref_V = a.positive("vref_V");
  b.adc_conversion_delay_ns = a.nonneg("conversion_delay_ns", kNaN);
  if (b.adc_conversion_delay_ns * 1e-9 >= 0.4 / b.f_pwm_Hz) {
    a.fail("conversion_delay_ns", "must be < 40 % of the PWM period", a.line_of("conversion_delay_ns"));
  }
  Section c = section(path, doc, "current_sense", true);
  c.allow({"shunt_ohm", "amp_gain", "amp_offset_V"});
  b.shunt_ohm = c.positive("shunt_ohm");
  b.amp_gain = c.positive("amp_gain");
  b.amp_offset_V = c.num("amp_offset_V");
  if (!(b.amp_offset_V > 0 && b.amp_offset_V < b.adc_vref_V)) c.fail("amp_offset_V", "must lie inside (0, vref_V)", c.line_of("amp_offset_V"));
  Section bs = section(path, doc, "bus_sense", true);
  bs.allow({"divider"});
  b.bus_divider = bs.positive("divider");
  Section l = section(path, doc, "limits", true);
  l.allow({"v_bus_nominal_V", "v_bus_max_V", "v_bus_min_V", "i_trip_A", "i_max_A"});
  b.v_bus_nominal_V = l.positive("v_bus_nominal_V");
  b.v_bus_max_V = l.positive("v_bus_max_V");
  b.v_bus_min_V = l.num("v_bus_min_V");
  b.i_trip_A = l.positive("i_trip_A");
  b.i_max_A = l.positive("i_max_A");
  if (!(b.v_bus_min_V < b.v_bus_nominal_V && b.v_bus_nominal_V < b.v_bus_max_V)) {
    l.fail("v_bus_nominal_V", "must satisfy v_bus_min_V < nominal < v_bus_max_V", l.line_of("v_bus_nominal_V"));
  }
  if (b.bus_divider * b.v_bus_max_V > b.adc_vref_V) bs.fail("divider", "v_bus_max_V would saturate the ADC", bs.line_of("divider"));
  if (b.i_max_A > b.i_trip_A) l.fail("i_max_A", "must be <= i_trip_A", l.line_of("i_max_A"));
  const double i_fs = std::min(b.amp_offset_V, b.adc_vref_V - b.amp_offset_V) / (b.amp_gain * b.shunt_ohm);
  if (b.i_trip_A >= i_fs) l.fail("i_trip_A", "must be below the measurable range " + Section::fmt(i_fs) + " A", l.line_of("i_trip_A"));
  return b;
}

void check_board_matches_firmware(const Board& b) {
  namespace fw = hinf::board;
  std::ostringstream os;
  auto cmp = [&](const char* key, double file_v, double fw_v) {
    if (std::fabs(file_v - fw_v) > 1e-12 * std::max(1.0, std::fabs(fw_v))) {
      os << "\n  " << key << ": file " << file_v << ", firmware " << fw_v;
    }
  };
  if (b.name != fw::kName) os << "\n  board.name: file '" << b.name << "', firmware '" << fw::kName << "'";
  cmp("timer.f_timer_Hz", b.f_timer_Hz, fw::f_timer_Hz);
  cmp("timer.f_pwm_Hz", b.f_pwm_Hz, fw::f_pwm_Hz);
  cmp("timer.dead_time_ns", b.dead_time_ns, fw::dead_time_ns);
  if (b.update_at_peak != fw::pwm_update_at_peak)
    os << "\n  timer.update_event: file '" << (b.update_at_peak ? "peak" : "valley") << "', firmware '"
       << (fw::pwm_update_at_peak ? "peak" : "valley") << "'";
  cmp("adc.bits", b.adc_bits, fw::adc_bits);
  cmp("adc.vref_V", b.adc_vref_V, fw::adc_vref_V);
  cmp("adc.conversion_delay_ns", b.adc_conversion_delay_ns, fw::adc_conversion_delay_ns);
  cmp("current_sense.shunt_ohm", b.shunt_ohm, fw::shunt_ohm);
  cmp("current_sense.amp_gain", b.amp_gain, fw::amp_gain);
  cmp("current_sense.amp_offset_V", b.amp_offset_V, fw::amp_offset_V);
  cmp("bus_sense.divider", b.bus_divider, fw::bus_divider);
  cmp("limits.v_bus_nominal_V", b.v_bus_nominal_V, fw::v_bus_nominal_V);
  cmp("limits.v_bus_max_V", b.v_bus_max_V, fw::v_bus_max_V);
  cmp("limits.v_bus_min_V", b.v_bus_min_V, fw::v_bus_min_V);
  cmp("limits.i_trip_A", b.i_trip_A, fw::i_trip_A);
  cmp("limits.i_max_A", b.i_max_A, fw::i_max_A);
  if (!os.str().empty()) {
    throw ConfigError(b.file + ": board file differs from the board compiled into the firmware (rebuild with -DHINF_BOARD=" +
                      b.file + "):" + os.str());
  }
}

Motor load_motor(const std::string& path) {
  const toml::table doc = parse(path, "motor");
  allow_sections(path, doc, {"motor"});
  Section s = section(path, doc, "motor", true);
  s.allow({"name", "R_ohm", "L_H", "phi_Wb", "pole_pairs", "F_Nms", "J_kgm2", "KT_NmPerA"});
  Motor m;
  m.file = path;
  m.name = s.str("name");
  m.R_ohm = s.positive("R_ohm");
  m.L_H = s.positive("L_H");
  m.phi_Wb = s.positive("phi_Wb");
  m.pole_pairs = static_cast<int>(s.integer("pole_pairs"));
  if (m.pole_pairs < 1 || m.pole_pairs > 64) s.fail("pole_pairs", "must be 1..64", s.line_of("pole_pairs"));
  m.F_Nms = s.nonneg("F_Nms", kNaN);
  m.J_kgm2 = s.positive("J_kgm2");
  if (s.has("KT_NmPerA")) {
    m.KT_NmPerA = s.positive("KT_NmPerA");
  } else {
    m.KT_NmPerA = 1.5 * m.pole_pairs * m.phi_Wb;  // SPMSM: KT = (3/2) p phi (paper gives none)
    m.KT_defaulted = true;
  }
  return m;
}

Scenario load_scenario(const std::string& path) {
  const toml::table doc = parse(path, "scenario");
  allow_sections(path, doc, {"scenario", "reference", "load", "measurement", "inverter", "bus", "initial", "variation", "fault", "output", "paper", "expect"});
  Scenario sc;
  sc.file = path;
  const fs::path dir = fs::path(path).parent_path();
  Section s = section(path, doc, "scenario", true);
  s.allow({"name", "description", "figure", "duration_s", "motor", "board", "design", "angle_source", "seed"});
  sc.name = s.str("name");
  sc.description = s.str("description", "");
  sc.figure = static_cast<int>(s.integer("figure", 0));
  sc.duration_s = s.positive("duration_s");
  if (sc.duration_s > 3600) s.fail("duration_s", "must be <= 3600 s", s.line_of("duration_s"));
  auto file_key = [&](const char* k) {
    const std::string rel = s.str(k);
    const fs::path p = fs::path(rel).is_absolute() ? fs::path(rel) : dir / rel;
    if (!fs::exists(p)) s.fail(k, "file not found: " + p.string(), s.line_of(k));
    return p.lexically_normal().string();
  };
  sc.motor_file = file_key("motor");
  sc.board_file = file_key("board");
  sc.motor = load_motor(sc.motor_file);
  sc.board = load_board(sc.board_file);
  sc.design = s.str("design", "paper");
  sc.angle_source = s.str("angle_source", "estimated");
  if (sc.angle_source != "estimated" && sc.angle_source != "true") {
    s.fail("angle_source", "expected 'estimated' or 'true'", s.line_of("angle_source"));
  }
  const std::int64_t seed = s.integer("seed", 1);
  if (seed < 0) s.fail("seed", "must be >= 0", s.line_of("seed"));
  sc.seed = static_cast<std::uint64_t>(seed);

  Section r = section(path, doc, "reference", true);
  r.allow({"profile", "unit", "value", "scale"});
  sc.ref_profile = r.choice<RefProfile>("profile", {{"paper31", RefProfile::paper31}, {"constant", RefProfile::constant}, {"zero", RefProfile::zero}}, RefProfile::paper31);
  if (!r.has("unit")) r.fail("unit", "missing (required: 'rpm' or 'rad_s'; the paper does not state it)");
  sc.ref_unit = r.choice<SpeedUnit>("unit", {{"rpm", SpeedUnit::rpm}, {"rad_s", SpeedUnit::rad_s}}, SpeedUnit::rpm);
  sc.ref_value = r.num("value", 0.0);
  if (sc.ref_profile == RefProfile::constant && !r.has("value")) r.fail("value", "missing (required for profile = 'constant')");
  sc.ref_scale = r.num("scale", 1.0);

  Section l = section(path, doc, "load", false);
  l.allow({"kind", "amplitude_Nm", "freq_Hz", "value_Nm", "t_s"});
  sc.load = l.choice<LoadKind>("kind", {{"none", LoadKind::none}, {"constant", LoadKind::constant}, {"sine", LoadKind::sine}, {"step", LoadKind::step}}, LoadKind::none);
  sc.load_amplitude_Nm = l.num("amplitude_Nm", 0.0);
  sc.load_freq_Hz = l.nonneg("freq_Hz", 0.0);
  sc.load_value_Nm = l.num("value_Nm", 0.0);
  sc.load_step_t_s = l.nonneg("t_s", 0.0);
  if (sc.load == LoadKind::sine && !(l.has("amplitude_Nm") && l.has("freq_Hz"))) l.fail("amplitude_Nm", "kind = 'sine' needs amplitude_Nm and freq_Hz");
  if ((sc.load == LoadKind::constant || sc.load == LoadKind::step) && !l.has("value_Nm")) l.fail("value_Nm", "missing (required for this kind)");
  if (std::fabs(sc.load_amplitude_Nm) > 10 || std::fabs(sc.load_value_Nm) > 10) l.fail("amplitude_Nm", "load torque above 10 N m is not physical for this drive");

  Section m = section(path, doc, "measurement", false);
  m.allow({"perturbation", "snr_dB", "signal_rms_A", "noise_A_rms", "offset_A", "gain_error"});
  sc.perturbation = m.choice<Perturbation>("perturbation", {{"none", Perturbation::none}, {"eq33", Perturbation::eq33}, {"eq34", Perturbation::eq34}}, Perturbation::none);
  if (m.has("snr_dB")) {
    sc.snr_set = true;
    sc.snr_dB = m.num("snr_dB");
    if (!m.has("signal_rms_A")) m.fail("signal_rms_A", "missing (snr_dB is relative to this signal level)");
    sc.signal_rms_A = m.positive("signal_rms_A");
    if (m.has("noise_A_rms")) m.fail("noise_A_rms", "give either snr_dB or noise_A_rms, not both", m.line_of("noise_A_rms"));
    sc.noise_A_rms = sc.signal_rms_A / std::pow(10.0, sc.snr_dB / 20.0);
  } else {
    sc.noise_A_rms = m.nonneg("noise_A_rms", 0.0);
  }
  sc.offset_A = m.num("offset_A", 0.0);
  sc.gain_error = m.num("gain_error", 0.0);
  if (std::fabs(sc.gain_error) >= 0.5) m.fail("gain_error", "must be within (-0.5, 0.5)", m.line_of("gain_error"));

  Section inv = section(path, doc, "inverter", false);
  inv.allow({"dead_zone_V", "dead_zone_kind", "dead_time", "break_comparator"});
  sc.dead_zone_V = inv.nonneg("dead_zone_V", 0.0);
  sc.dead_zone_kind = inv.choice<DeadZoneKind>("dead_zone_kind", {{"dead_zone", DeadZoneKind::dead_zone}, {"backlash", DeadZoneKind::backlash}}, DeadZoneKind::dead_zone);
  sc.dead_time_enabled = inv.boolean("dead_time", true);
  sc.break_comparator = inv.boolean("break_comparator", true);

  Section b = section(path, doc, "bus", false);
  b.allow({"model", "v_source_V", "r_source_ohm", "c_bus_F"});
  sc.bus = b.choice<BusModel>("model", {{"ideal", BusModel::ideal}, {"rc", BusModel::rc}}, BusModel::ideal);
  sc.v_source_V = b.has("v_source_V") ? b.positive("v_source_V") : sc.board.v_bus_nominal_V;
  if (sc.v_source_V > sc.board.v_bus_max_V) b.fail("v_source_V", "above the board's v_bus_max_V", b.line_of("v_source_V"));
  if (sc.bus == BusModel::rc) {
    sc.r_source_ohm = b.positive("r_source_ohm");
    sc.c_bus_F = b.positive("c_bus_F");
  } else if (b.has("r_source_ohm") || b.has("c_bus_F")) {
    b.fail("r_source_ohm", "only for model = 'rc'");
  }

  Section ini = section(path, doc, "initial", false);
  ini.allow({"theta_rad", "omega_rad_s"});
  sc.theta0_rad = ini.num("theta_rad", 0.0);
  sc.omega0_rad_s = ini.num("omega_rad_s", 0.0);

  if (const toml::node* vn = doc.get("variation")) {
    const toml::array* arr = vn->as_array();
    if (!arr) throw ConfigError(path + ":" + std::to_string(vn->source().begin.line) + ": 'variation' must be an array of tables ([[variation]])");
    for (const toml::node& e : *arr) {
      if (!e.is_table()) throw ConfigError(path + ":" + std::to_string(e.source().begin.line) + ": [[variation]] entries must be tables");
      Section v(path, "variation", e.as_table(), static_cast<int>(e.source().begin.line));
      v.allow({"param", "shape", "amplitude", "tau_s", "freq_Hz", "t0_s"});
      Variation var;
      if (!v.has("param")) v.fail("param", "missing (required: R_ohm, L_H or F_Nms)");
      var.param = v.choice<VarParam>("param", {{"R_ohm", VarParam::R_ohm}, {"L_H", VarParam::L_H}, {"F_Nms", VarParam::F_Nms}}, VarParam::R_ohm);
      if (!v.has("shape")) v.fail("shape", "missing (required: exp_rise, sine or step)");
      var.shape = v.choice<VarShape>("shape", {{"exp_rise", VarShape::exp_rise}, {"sine", VarShape::sine}, {"step", VarShape::step}}, VarShape::step);
      var.amplitude = v.num("amplitude");
      if (std::fabs(var.amplitude) >= 0.95) v.fail("amplitude", "relative amplitude must be within (-0.95, 0.95)", v.line_of("amplitude"));
      var.tau_s = v.has("tau_s") ? v.positive("tau_s") : 1.0;
      var.freq_Hz = v.has("freq_Hz") ? v.positive("freq_Hz") : 1.0;
      var.t0_s = v.nonneg("t0_s", 0.0);
      sc.variations.push_back(var);
    }
  }

  if (const toml::node* fn = doc.get("fault")) {
    const toml::array* arr = fn->as_array();
    if (!arr) throw ConfigError(path + ":" + std::to_string(fn->source().begin.line) + ": 'fault' must be an array of tables ([[fault]])");
    for (const toml::node& e : *arr) {
      if (!e.is_table()) throw ConfigError(path + ":" + std::to_string(e.source().begin.line) + ": [[fault]] entries must be tables");
      sc.faults.push_back(parse_fault(Section(path, "fault", e.as_table(), static_cast<int>(e.source().begin.line)), sc));
    }
  }

  Section o = section(path, doc, "output", false);
  o.allow({"decimation", "settle_time_s"});
  const std::int64_t dec = o.integer("decimation", 20);
  if (dec < 1 || dec > 1000000) o.fail("decimation", "must be >= 1", o.line_of("decimation"));
  sc.decimation = static_cast<int>(dec);
  sc.settle_time_s = o.nonneg("settle_time_s", 0.5);
  if (sc.settle_time_s >= sc.duration_s) o.fail("settle_time_s", "must be shorter than scenario.duration_s", o.line_of("settle_time_s"));

  Section ex = section(path, doc, "expect", false);
  ex.allow({"fault"});
  if (ex.has("fault")) sc.expect_faults = ex.strings("fault");
  for (const std::string& f : sc.expect_faults) {
    if (!is_fault_name(f)) ex.fail("fault", "unknown fault '" + f + "' (expected one of: " + fault_name_list() + ")", ex.line_of("fault"));
  }

  Section pp = section(path, doc, "paper", false);
  pp.allow({"max_abs_id_A", "max_abs_iq_err_A", "max_speed_err_rpm", "text"});
  sc.paper_max_abs_id_A = pp.num("max_abs_id_A", kNaN);
  sc.paper_max_abs_iq_err_A = pp.num("max_abs_iq_err_A", kNaN);
  sc.paper_max_speed_err_rpm = pp.num("max_speed_err_rpm", kNaN);
  sc.paper_text = pp.str("text", "");
  return sc;
}

RefSample paper31(double t) {
  // (31), piecewise linear, in the profile's own unit (value, slope per second)
  struct Piece {
    double t_end, slope, offset;
  };
  static constexpr Piece kPieces[] = {{0.5, 0, 0},        {1.5, 750, -375},      {3.5, 0, 750},  {4.5, 750, -1875},
                                      {6.5, 0, 1500},     {7.5, -2250, 16125},   {9.0, 0, -750}, {9.5, 1500, -14250},
                                      {1e300, 0, 0}};
  if (t < 0) return {0, 0};
  for (const Piece& p : kPieces) {
    if (t < p.t_end) return {p.slope * t + p.offset, p.slope};
  }
  return {0, 0};
}

RefSample reference(const Scenario& s, double t) {
  RefSample r{0, 0};
  if (s.ref_profile == RefProfile::paper31) {
    r = paper31(t);
  } else if (s.ref_profile == RefProfile::constant) {
    r = {s.ref_value, 0};
  }
  const double k = s.ref_scale * (s.ref_unit == SpeedUnit::rpm ? 2.0 * M_PI / 60.0 : 1.0);
  return {r.omega_rad_s * k, r.domega_rad_s2 * k};
}

double load_torque_Nm(const Scenario& s, double t) {
  switch (s.load) {
    case LoadKind::none: return 0;
    case LoadKind::constant: return s.load_value_Nm;
    case LoadKind::sine: return s.load_amplitude_Nm * std::sin(2 * M_PI * s.load_freq_Hz * t);
    case LoadKind::step: return t >= s.load_step_t_s ? s.load_value_Nm : 0.0;
  }
  return 0;
}

double variation_factor(const Scenario& s, VarParam p, double t) {
  double f = 1.0;
  for (const Variation& v : s.variations) {
    if (v.param != p || t < v.t0_s) continue;
    const double tt = t - v.t0_s;
    switch (v.shape) {
      case VarShape::exp_rise: f *= 1.0 + v.amplitude * (1.0 - std::exp(-tt / v.tau_s)); break;
      case VarShape::sine: f *= 1.0 + v.amplitude * std::sin(2 * M_PI * v.freq_Hz * tt); break;
      case VarShape::step: f *= 1.0 + v.amplitude; break;
    }
  }
  return f;
}

}  // namespace hinf::sim
