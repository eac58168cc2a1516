// QEMU mps2-an386 image: the firmware application's ISR path (hinf::app::isr_adc_eoc and the
// main loop, Cortex-M4 build of hinf_fw_app) replayed on the inputs recorded from an emulator run
// of the host build (replay/isr_vectors.h). Every output must be bit-identical to the host's:
// compare values, MOE, the number of compare writes, every probe channel (hash), and the bytes
// written to the stream.
//
//   qemu-system-arm -M mps2-an386 -nographic -monitor none -semihosting-config enable=on,target=native
//                   -kernel hinf_isr_replay.elf [-append <mode>]
// Modes: (none) replay and compare, exit 0 only if everything matches, else 1;
//        corrupt  flip one recorded output bit (period 5000, compare a) -> must exit 1 naming it;
//        icount   the same replay inside the harness icount_h_isr_adc_eoc (`icount.py isr` counts
//                 the instructions of every isr_adc_eoc call).
#include <cstdint>

#include "board/board_config.h"
#include "golden_check.h"
#include "hal/hal.h"
#include "replay/isr_vectors.h"
#include "replay_hal.h"
#include "semihosting.h"

namespace {

using hinf::golden::Line;
namespace rp = hinf::replay;

constexpr bool same(const char* a, const char* b) {
  while (*a != '\0' && *a == *b) {
    ++a;
    ++b;
  }
  return *a == *b;
}
static_assert(same(rp::kBoardName, hinf::board::kName),
              "the recording was made with another board file than the one this image is compiled with");

bool g_corrupt = false;
constexpr std::uint32_t kCorruptPeriod = 5000U;

struct Result {
  std::uint32_t mismatches = 0;
  std::uint32_t first = 0xFFFFFFFFU;
  std::uint32_t isr_calls = 0;
};

void print(const Line& l) { hinf::semi::write0(l.c_str()); }

// A main-loop call c (0 = init, else background) with the recorded stream traffic.
void host_call(const rp::Recording& r, std::uint32_t c, std::uint32_t& next_call, Result& res) {
  rp::Captured& cap = rp::captured();
  const rp::HostCall* hc = nullptr;
  if (next_call < r.n_calls && r.calls[next_call].call == c) hc = &r.calls[next_call++];
  if (hc != nullptr) cap.rx_avail = hc->rx_off + hc->rx_len;
  cap.tx_expect = hc != nullptr ? r.tx + hc->tx_off : nullptr;
  cap.tx_expect_len = hc != nullptr ? hc->tx_len : 0U;
  cap.tx_written = 0U;
  cap.tx_mismatch = false;
  if (c == 0U) {
    hinf::app::init();
  } else {
    hinf::app::background();
  }
  if (cap.tx_mismatch || cap.tx_written != cap.tx_expect_len) {
    if (res.mismatches++ == 0U) {
      Line l;
      l.str("MISMATCH ").str(r.design).str(" main-loop call ").dec(c).str(": stream output differs (wrote ")
          .dec(cap.tx_written).str(" bytes, expected ").dec(cap.tx_expect_len).str(")\n");
      print(l);
    }
  }
}

// CALLED per period: inputs -> ISR -> compare. Inline into the harness (not counted).
inline __attribute__((always_inline)) void period(const rp::Recording& r, std::uint32_t k, Result& res) {
  rp::Captured& cap = rp::captured();
  const rp::IsrIn& in = r.in[k];
  cap.adc = hinf::hal::AdcInjected{in.adc[0], in.adc[1], in.adc[2], in.adc[3]};
  cap.encoder_q32 = in.encoder_q32;
  cap.time_us = in.time_us;
  cap.break_latched = (in.flags & 1U) != 0U;
  cap.moe = (in.flags & 2U) != 0U;
  hinf::hal::g_probes.written = 0U;
  const std::uint32_t w0 = cap.compare_writes;
  hinf::app::isr_adc_eoc();
  ++res.isr_calls;
  std::uint32_t h = rp::fnv1a_word(rp::kFnvSeed, hinf::hal::g_probes.written);
  for (std::int32_t v : hinf::hal::g_probes.value) h = rp::fnv1a_word(h, static_cast<std::uint32_t>(v));
  const std::uint32_t w = cap.compare_writes - w0;
  const std::uint32_t flags = (cap.moe ? 1U : 0U) | ((w > 127U ? 127U : w) << 1U);
  const rp::IsrOut& ex = r.out[k];
  const std::uint16_t ex_a = static_cast<std::uint16_t>(ex.cmp[0] ^ ((g_corrupt && k == kCorruptPeriod) ? 1U : 0U));
  if (cap.cmp.a != ex_a || cap.cmp.b != ex.cmp[1] || cap.cmp.c != ex.cmp[2] || flags != ex.flags || h != ex.probe_hash) {
    if (res.mismatches++ == 0U) {
      res.first = k;
      Line l;
      l.str("MISMATCH ").str(r.design).str(" period ").dec(k).str(": cmp ").dec(cap.cmp.a).str(",").dec(cap.cmp.b)
          .str(",").dec(cap.cmp.c).str(" flags ").dec(flags).str(" probes ").hex32(h).str(" expected ").dec(ex_a)
          .str(",").dec(ex.cmp[1]).str(",").dec(ex.cmp[2]).str(" flags ").dec(ex.flags).str(" probes ").hex32(ex.probe_hash)
          .str("\n");
      print(l);
    }
  }
}

Result g_res[sizeof rp::kRecordings / sizeof rp::kRecordings[0]];

}  // namespace

// The whole replay of every recording. In `icount` mode `icount.py isr` counts the instructions of
// each isr_adc_eoc call made from here (entry to return; this loop is not counted).
extern "C" __attribute__((noinline)) void icount_h_isr_adc_eoc() {
  std::uint32_t r_i = 0;
  for (const rp::Recording& r : rp::kRecordings) {
    Result& res = g_res[r_i++];
    rp::replay_reset(r.rx);
    std::uint32_t next_call = 0;
    host_call(r, 0U, next_call, res);
    host_call(r, 1U, next_call, res);
    for (std::uint32_t k = 0; k < r.periods; ++k) {
      period(r, k, res);
      host_call(r, k + 2U, next_call, res);
    }
  }
}

int main() {
  char cmdline[128];
  (void)hinf::semi::get_cmdline(cmdline, sizeof cmdline);
  // mode = second word of the command line ("<image> <mode>")
  const char* p = cmdline;
  while (*p == ' ') ++p;
  while (*p != '\0' && *p != ' ') ++p;
  while (*p == ' ') ++p;
  const bool icount = same(p, "icount");
  g_corrupt = same(p, "corrupt");
  if (!icount && !g_corrupt && *p != '\0') {
    Line l;
    l.str("unknown mode '").str(p).str("' (expected: none, corrupt or icount)\n");
    print(l);
    return 2;
  }
  icount_h_isr_adc_eoc();
  std::uint32_t bad = 0, calls = 0;
  std::uint32_t r_i = 0;
  for (const rp::Recording& r : rp::kRecordings) {
    const Result& res = g_res[r_i++];
    Line l;
    l.str("ISR REPLAY design=").str(r.design).str(" angle=").str(r.angle).str(" periods=").dec(r.periods)
        .str(" isr_calls=").dec(res.isr_calls).str(" mismatches=").dec(res.mismatches).str("\n");
    print(l);
    bad += res.mismatches;
    calls += res.isr_calls;
  }
  if (icount) {
    Line l;
    l.str("ICOUNT isr_adc_eoc harness=icount_h_isr_adc_eoc entry=")
        .hex32(static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(&hinf::app::isr_adc_eoc)) & ~1U)
        .str(" calls=").dec(calls).str("\n");
    print(l);
  }
  print(Line().str(bad == 0U ? "ISR REPLAY OK: bit-identical to the host\n" : "ISR REPLAY FAILED\n"));
  return bad == 0U ? 0 : 1;
}
