// libFuzzer target: the framed command handler of the firmware application (firmware/app/
// frames.cpp via the real poll_commands/background), with the drive idle or running.
// Input: byte 0 = mode (bit 0: run the drive first; bit 1: the stream accepts only 40 bytes
// per write, so replies are cut), then the stream bytes, fed in chunks of (byte 1 % 32 + 1)
// bytes with one ISR period and one main-loop step between chunks.
// Invariants (trap on violation): with a full-size stream, every frame the firmware writes
// decodes without rejection and is a response, an error reply or telemetry; the gates are
// never on while the drive is idle, stopped or in fault.
#include <cstddef>
#include <cstdint>

#include "app/app_state.h"
#include "fuzz_hal.h"
#include "hal/hal.h"
#include "proto/messages.h"
#include "proto/proto.h"

namespace {
namespace app = hinf::app;
namespace proto = hinf::proto;

void check_gates() {
  const auto st = static_cast<app::DriveState>(app::app().drive.shared.state_published.load());
  if ((st == app::DriveState::idle || st == app::DriveState::fault || st == app::DriveState::offset_cal) && fuzz_hal::s().gates)
    __builtin_trap();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  fuzz_hal::reset();
  app::init();
  const std::uint8_t mode = data[0];
  const std::size_t chunk = static_cast<std::size_t>(data[1] % 32U) + 1U;
  if (mode & 1U) fuzz_hal::go_run();
  if (mode & 2U) fuzz_hal::s().tx_capacity_per_write = 40;
  for (std::size_t k = 2; k < size; k += chunk) {
    fuzz_hal::feed(data + k, size - k < chunk ? size - k : chunk);
    app::isr_adc_eoc();
    app::background();
    check_gates();
  }
  for (int k = 0; k < 40; ++k) {  // let telemetry / a pending speed command come out
    app::isr_adc_eoc();
    app::background();
  }
  check_gates();
  if (!(mode & 2U)) {
    proto::FrameDecoder d;
    for (std::uint8_t b : fuzz_hal::s().tx) {
      const auto e = d.feed(b);
      if (e == proto::FrameDecoder::Event::rejected) __builtin_trap();
      if (e == proto::FrameDecoder::Event::frame) {
        const std::uint8_t t = d.frame().type;
        if (!(t & proto::kResponseBit)) __builtin_trap();  // responses, error (0xFF), telemetry (0xC0)
      }
    }
  }
  return 0;
}
