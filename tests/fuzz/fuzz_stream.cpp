// libFuzzer target: the mixed command stream (issue 14): console text, frames and garbage
// interleaved on the one HAL byte stream, through the real poll_commands/background, the drive
// idle or running. Input: byte 0 = mode (bit 0: run the drive first; bit 1: the probe is a frame,
// else a console line), byte 1 = chunk size (% 32 + 1), then the stream, fed in chunks with one
// PWM period between chunks (the clock advances 50 us a period).
// Invariant (trap on violation): after ANY such stream, a sender that waits the frame timeout
// (firmware/proto/proto.h, kFrameTimeout_us) and then sends a well-formed stop, as the line
// "\nstop\n" or as the frame 00 <stop> 00, gets its answer ("ok stop", or the stop response with
// its sequence number) and the drive is stopped (not in offset calibration, alignment or RUN)
// one period later. Also: the gates are never on while idle or in fault.
#include <cstddef>
#include <cstdint>
#include <string>

#include "app/app_state.h"
#include "fuzz_hal.h"
#include "hal/hal.h"
#include "proto/messages.h"
#include "proto/proto.h"

namespace {
namespace app = hinf::app;
namespace proto = hinf::proto;

app::DriveState state() { return static_cast<app::DriveState>(app::app().drive.shared.state_published.load()); }
void check_gates() {
  const app::DriveState st = state();
  if ((st == app::DriveState::idle || st == app::DriveState::fault) && fuzz_hal::s().gates) __builtin_trap();
}
void period() {
  fuzz_hal::isr_period();
  hinf::app::background();
  check_gates();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  fuzz_hal::reset();
  app::init();
  const std::uint8_t mode = data[0];
  const std::size_t chunk = static_cast<std::size_t>(data[1] % 32U) + 1U;
  if (mode & 1U) fuzz_hal::go_run();
  for (std::size_t k = 2; k < size; k += chunk) {
    fuzz_hal::feed(data + k, size - k < chunk ? size - k : chunk);
    period();
  }
  // the sender waits out a partial frame of its own (just over the timeout)
  for (std::uint32_t t = 0; t <= proto::kFrameTimeout_us; t += 50U) period();
  const std::size_t tx0 = fuzz_hal::s().tx.size();
  constexpr std::uint8_t kSeq = 0xA5U;
  if (mode & 2U) {
    std::uint8_t w[proto::kMaxWireBytes];
    const std::size_t n = proto::encode_frame(static_cast<std::uint8_t>(proto::Msg::stop), kSeq, nullptr, 0U, w, sizeof w);
    fuzz_hal::feed(w, n);
  } else {
    const char probe[] = "\nstop\n";
    fuzz_hal::feed(reinterpret_cast<const std::uint8_t*>(probe), sizeof probe - 1U);
  }
  period();
  period();
  const app::DriveState st = state();
  if (st == app::DriveState::run || st == app::DriveState::align || st == app::DriveState::offset_cal) __builtin_trap();
  // the answer, in what the firmware wrote after the probe (a host's decoder on that part)
  proto::FrameDecoder d;
  std::string line;
  bool answered = false;
  const auto& tx = fuzz_hal::s().tx;
  for (std::size_t k = tx0; k < tx.size() && !answered; ++k) {
    const auto e = d.feed(tx[k], 0U);
    if (e == proto::FrameDecoder::Event::frame) {
      answered = (mode & 2U) && d.frame().seq == kSeq &&
                 d.frame().type == (static_cast<std::uint8_t>(proto::Msg::stop) | proto::kResponseBit);
    } else if (e == proto::FrameDecoder::Event::text) {
      if (tx[k] != '\n') {
        line.push_back(static_cast<char>(tx[k]));
        continue;
      }
      answered = !(mode & 2U) && line == "ok stop";
      line.clear();
    }
  }
  if (!answered) __builtin_trap();
  return 0;
}
