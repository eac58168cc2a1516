// Host recorder of the ISR replay: runs a scenario in the emulator with the REAL firmware
// application (hinf_fw_app, host build) and records everything that crosses the HAL contract
// per ISR call and per main-loop call (tests/target/isr_replay_types.h), as a C++ header for the
// Cortex-M4 replay image.
//
//   isr_record --scenario <file.toml> --duration <s> --angle <src> --design <d> [--design <d2> ...]
//              --out <isr_vectors.h>
//
// One recording per --design (same scenario, angle source and duration). A design the firmware
// refuses is an error (exit 2), not an empty recording.
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "board/board_config.h"
#include "config/exit_codes.h"
#include "hal/hal.h"
#include "hal_host/registers.h"
#include "isr_replay_types.h"
#include "sim/runner.h"

namespace {

namespace hal = hinf::hal;
namespace host = hinf::hal::host;
using hinf::replay::HostCall;
using hinf::replay::IsrIn;
using hinf::replay::IsrOut;

struct Rec {
  std::string design, angle;
  std::vector<IsrIn> in;
  std::vector<IsrOut> out;
  std::vector<HostCall> calls;
  std::vector<std::uint8_t> rx, tx;
  std::uint32_t n_host_calls = 0;  // main-loop calls seen (init included)
  std::size_t rx_left = 0;         // rx bytes not consumed after the previous call
  bool bad_order = false;
  std::string error;
};
Rec* g_rec = nullptr;

std::uint32_t probe_hash() {
  std::uint32_t h = hinf::replay::fnv1a_word(hinf::replay::kFnvSeed, hal::g_probes.written);
  for (std::int32_t v : hal::g_probes.value) h = hinf::replay::fnv1a_word(h, static_cast<std::uint32_t>(v));
  return h;
}

// A main-loop call (init or background) with its stream traffic.
void host_call(void (*fn)()) {
  Rec& rc = *g_rec;
  host::Registers& r = host::regs();
  // the runner alternates: init, background, then (ISR, background)*: call c = ISR count + 2
  const std::uint32_t c = rc.n_host_calls++;
  if (c >= 2U && c != rc.in.size() + 1U) rc.bad_order = true;
  const std::size_t fresh = r.rx.size() - rc.rx_left;
  HostCall hc{c, static_cast<std::uint32_t>(rc.rx.size()), static_cast<std::uint32_t>(fresh),
              static_cast<std::uint32_t>(rc.tx.size()), 0U};
  for (std::size_t k = rc.rx_left; k < r.rx.size(); ++k) rc.rx.push_back(r.rx[k]);
  const std::size_t tx0 = r.tx.size();
  fn();
  for (std::size_t k = tx0; k < r.tx.size(); ++k) rc.tx.push_back(r.tx[k]);
  hc.tx_len = static_cast<std::uint32_t>(r.tx.size() - tx0);
  rc.rx_left = r.rx.size();
  if (hc.rx_len != 0U || hc.tx_len != 0U) rc.calls.push_back(hc);
}
void rec_init() { host_call(&hinf::app::init); }
void rec_background() { host_call(&hinf::app::background); }

// CALLED (by the emulator) at the ISR instant.
void rec_isr() {
  Rec& rc = *g_rec;
  host::Registers& r = host::regs();
  if (rc.n_host_calls != rc.in.size() + 2U) rc.bad_order = true;
  IsrIn in{};
  in.adc[0] = r.jdr.i_a_counts;
  in.adc[1] = r.jdr.i_b_counts;
  in.adc[2] = r.jdr.i_c_counts;
  in.adc[3] = r.jdr.v_bus_counts;
  in.encoder_q32 = r.encoder_q32;
  in.time_us = r.now_us;
  in.flags = static_cast<std::uint8_t>((r.break_latched ? 1U : 0U) | (r.moe ? 2U : 0U));
  const std::uint32_t writes0 = r.compare_writes;
  const std::size_t tx0 = r.tx.size(), rx0 = r.rx.size();
  hal::g_probes.written = 0U;
  hinf::app::isr_adc_eoc();
  if (r.tx.size() != tx0 || r.rx.size() != rx0) rc.error = "the ISR used the byte stream (not in the replay format)";
  IsrOut out{};
  out.cmp[0] = r.ccr_preload.a;
  out.cmp[1] = r.ccr_preload.b;
  out.cmp[2] = r.ccr_preload.c;
  const std::uint32_t w = r.compare_writes - writes0;
  out.flags = static_cast<std::uint8_t>((r.moe ? 1U : 0U) | ((w > 127U ? 127U : w) << 1U));
  out.probe_hash = probe_hash();
  rc.in.push_back(in);
  rc.out.push_back(out);
}

std::string c_str_lit(const std::string& s) {
  std::string r = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') r += '\\';
    r += c;
  }
  return r + "\"";
}

void write_bytes(std::ostream& o, const char* name, const std::vector<std::uint8_t>& b) {
  o << "inline constexpr std::uint8_t " << name << "[] = {";
  for (std::size_t k = 0; k < b.size(); ++k) o << (k % 24 == 0 ? "\n    " : "") << unsigned{b[k]} << ",";
  if (b.empty()) o << "0";
  o << "\n};\n";
}

constexpr const char* kUsage =
    "usage: isr_record --scenario <toml> --duration <s> --angle <src> --design <d>[:<angle>] [--design ...] --out <header>\n"
    "Runs the scenario with the firmware application for each design and records every HAL-contract\n"
    "input and output per ISR and main-loop call into <header> (the Cortex-M4 ISR replay's vectors,\n"
    "tests/target/replay/isr_vectors.h; written only when its text changes).\n"
    "exit status (host_sim/README.md): 0 ok; 1 internal error; 2 usage or input error, or the header not\n"
    "writable; 3 a run failed (stopped, faulted, or the runner's call order broken).\n";

int usage(const char* msg) {
  std::fprintf(stderr, "isr_record: error: %s\n%s", msg, kUsage);
  return hinf::exit_code::usage;
}

}  // namespace

int main(int argc, char** argv) {
  std::string scenario, out_path, angle;
  std::vector<std::string> designs;
  double duration = 0;
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return hinf::exit_code::ok;
    }
    if (k + 1 >= argc) return usage(("option " + a + " needs a value").c_str());
    const std::string v = argv[++k];
    if (a == "--scenario") scenario = v;
    else if (a == "--out") out_path = v;
    else if (a == "--angle") angle = v;
    else if (a == "--design") designs.push_back(v);
    else if (a == "--duration") {
      char* end = nullptr;
      duration = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(duration > 0)) return usage(("--duration: not a positive number: '" + v + "'").c_str());
    } else {
      return usage(("unknown option '" + a + "'").c_str());
    }
  }
  if (scenario.empty() || out_path.empty() || angle.empty() || designs.empty() || duration <= 0) {
    return usage("--scenario, --duration, --angle, --design and --out are required");
  }
  std::vector<Rec> recs;
  std::string scen_name;
  try {
    const hinf::sim::Scenario sc = hinf::sim::load_scenario(scenario);
    scen_name = sc.name;
    for (const std::string& dspec : designs) {
      // --design NAME or NAME:ANGLE (per-design angle source; default --angle)
      const std::size_t colon = dspec.find(':');
      const std::string d = dspec.substr(0, colon);
      const std::string a = colon == std::string::npos ? angle : dspec.substr(colon + 1);
      if (a != "true" && a != "estimated") return usage(("bad angle source in --design " + dspec).c_str());
      Rec rc;
      rc.design = d;
      rc.angle = a;
      g_rec = &rc;
      hinf::sim::RunOptions o;
      o.design = d;
      o.angle = a;
      o.duration_s = duration;
      o.plot = false;
      const hinf::sim::AppHooks hooks{&rec_init, &rec_isr, &rec_background};
      const hinf::sim::Metrics m = hinf::sim::run_scenario(sc, o, hooks);
      g_rec = nullptr;
      if (!rc.error.empty()) throw hinf::sim::SimError("design " + d + ": " + rc.error);
      if (rc.bad_order) throw hinf::sim::SimError("design " + d + ": the runner did not alternate ISR and background calls");
      if (!m.faults.empty()) throw hinf::sim::SimError("design " + d + ": the run faulted: " + m.faults[0].kind);
      std::fprintf(stderr, "isr_record: design %s: %zu ISR calls, %zu main-loop calls with traffic, controller '%s'\n",
                   d.c_str(), rc.in.size(), rc.calls.size(), m.controller.c_str());
      recs.push_back(std::move(rc));
    }
  } catch (const hinf::sim::ConfigError& e) {
    std::fprintf(stderr, "isr_record: error: %s\n", e.what());
    return hinf::exit_code::usage;
  } catch (const hinf::sim::SimError& e) {
    std::fprintf(stderr, "isr_record: run failed: %s\n", e.what());
    return hinf::exit_code::run_failed;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "isr_record: internal error: %s\n", e.what());
    return hinf::exit_code::internal;
  }

  std::ostringstream o;
  o << "// GENERATED by tests/target/replay_host/isr_record (host build); do not edit.\n"
       "// Regenerate: cmake --build build/host --target isr_vectors_regen\n"
       "// Scenario " << scen_name << " (" << scenario.substr(scenario.rfind('/') + 1) << "), " << duration
    << " s, angle source " << angle << ", board " << hinf::board::kName << ".\n"
       "#pragma once\n\n#include <cstdint>\n\n#include \"isr_replay_types.h\"\n\nnamespace hinf::replay {\n\n"
       "inline constexpr char kBoardName[] = " << c_str_lit(hinf::board::kName) << ";\n"
       "inline constexpr char kScenarioName[] = " << c_str_lit(scen_name) << ";\n\n";
  for (std::size_t r = 0; r < recs.size(); ++r) {
    const Rec& rc = recs[r];
    const std::string p = "r" + std::to_string(r) + "_";
    o << "// design " << rc.design << ": " << rc.in.size() << " periods\n";
    o << "inline constexpr IsrIn " << p << "in[] = {\n";
    for (const IsrIn& i : rc.in) {
      o << "{{" << i.adc[0] << "," << i.adc[1] << "," << i.adc[2] << "," << i.adc[3] << "}," << i.encoder_q32 << "u,"
        << i.time_us << "u," << unsigned{i.flags} << "},\n";
    }
    o << "};\ninline constexpr IsrOut " << p << "out[] = {\n";
    for (const IsrOut& x : rc.out) {
      o << "{{" << x.cmp[0] << "," << x.cmp[1] << "," << x.cmp[2] << "}," << unsigned{x.flags} << "," << x.probe_hash << "u},\n";
    }
    o << "};\ninline constexpr HostCall " << p << "calls[] = {\n";
    for (const HostCall& h : rc.calls) {
      o << "{" << h.call << "," << h.rx_off << "," << h.rx_len << "," << h.tx_off << "," << h.tx_len << "},\n";
    }
    if (rc.calls.empty()) o << "{0xFFFFFFFFu,0,0,0,0},\n";
    o << "};\n";
    write_bytes(o, (p + "rx").c_str(), rc.rx);
    write_bytes(o, (p + "tx").c_str(), rc.tx);
    o << "\n";
  }
  o << "inline constexpr Recording kRecordings[] = {\n";
  for (std::size_t r = 0; r < recs.size(); ++r) {
    const std::string p = "r" + std::to_string(r) + "_";
    o << "    {" << c_str_lit(recs[r].design) << ", " << c_str_lit(recs[r].angle) << ", " << recs[r].in.size() << "u, " << p
      << "in, " << p << "out, " << p << "calls, " << recs[r].calls.size() << "u, " << p << "rx, " << p << "tx},\n";
  }
  o << "};\n\n}  // namespace hinf::replay\n";
  const std::string text = o.str();
  std::ifstream old(out_path, std::ios::binary);
  if (old) {
    std::stringstream b;
    b << old.rdbuf();
    if (b.str() == text) return hinf::exit_code::ok;
  }
  std::ofstream f(out_path, std::ios::binary);
  if (!f || !(f << text)) {
    std::fprintf(stderr, "isr_record: error: cannot write %s\n", out_path.c_str());
    return hinf::exit_code::usage;
  }
  return hinf::exit_code::ok;
}
