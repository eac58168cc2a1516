// libFuzzer target: the ASCII console line parser (firmware/app/commands.cpp), drive idle or
// running. Input: byte 0 = mode (bit 0: run the drive first), then console text; 0x00 bytes
// become '\n' so every byte reaches the line parser (the frame path has its own target).
// Invariants (trap on violation): every line the firmware writes starts with "ok", "err" or
// "fault"; the gates are never on while the drive is idle or in fault.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "app/app_state.h"
#include "fuzz_hal.h"
#include "hal/hal.h"

namespace app = hinf::app;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  fuzz_hal::reset();
  app::init();
  if (data[0] & 1U) fuzz_hal::go_run();
  std::vector<std::uint8_t> text(data + 1, data + size);
  for (auto& b : text) {
    if (b == 0) b = '\n';
  }
  text.push_back('\n');
  fuzz_hal::s().tx.clear();
  // one line at a time, an ISR period between lines (state changes in between)
  std::size_t start = 0;
  for (std::size_t k = 0; k < text.size(); ++k) {
    if (text[k] != '\n') continue;
    fuzz_hal::feed(text.data() + start, k + 1 - start);
    start = k + 1;
    app::isr_adc_eoc();
    app::background();
    const auto st = static_cast<app::DriveState>(app::app().drive.shared.state_published.load());
    if ((st == app::DriveState::idle || st == app::DriveState::fault) && fuzz_hal::s().gates) __builtin_trap();
  }
  const auto& tx = fuzz_hal::s().tx;
  std::size_t line = 0;
  for (std::size_t k = 0; k < tx.size(); ++k) {
    if (tx[k] == 0) __builtin_trap();  // no frame: nothing here asks for one
    if (tx[k] != '\n') continue;
    const char* p = reinterpret_cast<const char*>(tx.data() + line);
    const std::size_t n = k - line;
    const bool ok = (n >= 2 && std::memcmp(p, "ok", 2) == 0) || (n >= 3 && std::memcmp(p, "err", 3) == 0) ||
                    (n >= 5 && std::memcmp(p, "fault", 5) == 0);
    if (!ok) __builtin_trap();
    line = k + 1;
  }
  return 0;
}
