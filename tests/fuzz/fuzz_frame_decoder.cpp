// libFuzzer target: the streaming frame decoder and COBS (firmware/proto).
// Invariants (trap on violation): every delivered frame has the current version and a length
// <= kMaxPayload, and re-encodes to a wire frame that decodes to the same fields; COBS of the
// raw input round-trips; no out-of-bounds access (ASan) or undefined behaviour (UBSan).
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "proto/proto.h"

namespace proto = hinf::proto;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  proto::FrameDecoder d;
  for (std::size_t k = 0; k < size; ++k) {
    if (d.feed(data[k], 0U) != proto::FrameDecoder::Event::frame) continue;
    const proto::Frame f = d.frame();
    if (f.version != proto::kVersion || f.len > proto::kMaxPayload) __builtin_trap();
    std::uint8_t w[proto::kMaxWireBytes];
    const std::size_t n = proto::encode_frame(f.type, f.seq, f.payload, f.len, w, sizeof w);
    if (n == 0 || n > sizeof w) __builtin_trap();
    proto::FrameDecoder d2;
    int frames = 0;
    for (std::size_t j = 0; j < n; ++j) {
      if (d2.feed(w[j], 0U) == proto::FrameDecoder::Event::frame) {
        ++frames;
        const proto::Frame& g = d2.frame();
        if (g.type != f.type || g.seq != f.seq || g.len != f.len || std::memcmp(g.payload, f.payload, f.len) != 0) __builtin_trap();
      }
    }
    if (frames != 1) __builtin_trap();
  }
  // COBS round trip of (a prefix of) the raw input
  const std::size_t m = size < 600 ? size : 600;
  std::uint8_t enc[700], dec[700];
  const std::size_t e = proto::cobs_encode(data, m, enc, sizeof enc);
  if (e == 0 || e > m + 1 + m / 254) __builtin_trap();
  for (std::size_t k = 0; k < e; ++k) {
    if (enc[k] == 0) __builtin_trap();
  }
  const std::size_t back = proto::cobs_decode(enc, e, dec, sizeof dec);
  if (back != m || std::memcmp(dec, data, m) != 0) __builtin_trap();
  // decoding arbitrary bytes never writes beyond the given capacity (ASan checks the stack array)
  std::uint8_t small[16];
  (void)proto::cobs_decode(data, size, small, sizeof small);
  return 0;
}
