// Framed, versioned binary protocol on the HAL byte stream (firmware/proto): COBS framing,
// CRC-16/CCITT-FALSE, a fixed header, bounded sizes, and a streaming decoder that shares the
// stream with the ASCII console. Specification: firmware/proto/README.md (the Python mirror is
// tools/hinfproto.py; tests/proto checks both produce the same bytes).
//
// Freestanding: no heap, no exceptions, no floating point; every buffer has a compile-time size
// and every index is checked against it. Integer only: the CRC is modulo-2 arithmetic on uint16
// (wraps by definition), the counters saturate at 2^32 - 1.
//
// Frame on the wire:   0x00  COBS( header | payload | crc16 )  0x00
//   header  = version u8 (kVersion), type u8, seq u8, payload length u8 (<= kMaxPayload)
//   crc16   = CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, not reflected, xorout 0; check value
//             0x29B1 for "123456789") over header and payload, sent little-endian.
//   Multi-byte payload fields are little-endian.
//
// Coexistence with the ASCII console (one stream, two front ends):
//   * ASCII lines never contain 0x00. A 0x00 byte always starts (or ends) a frame.
//   * Text mode (the initial mode): bytes are console text. A 0x00 discards any partial text
//     line and enters frame mode.
//   * Frame mode: 0x00 with nothing collected stays in frame mode (leading delimiter, or the
//     empty frame between two delimiters); non-zero bytes are collected; the next 0x00 ends the
//     frame, which is decoded and checked, and the decoder returns to text mode.
//   * A partial frame always ends, so a stray 0x00 cannot make the console deaf:
//       - text-like input: while every collected byte is console text (printable ASCII, TAB,
//         CR; the first byte may also be a newline), a newline after the first byte or the
//         length bound gives the bytes back as text (text_recovered) and returns to text mode.
//         A valid frame is never text-like past its second byte (the COBS copy of the version
//         byte 0x01), and its first byte (a COBS code byte) may be 0x0A, so no frame is
//         mistaken for text;
//       - length bound: a non-text partial frame longer than kMaxEncodedBytes is dropped
//         (oversized) and the decoder returns to text mode (the console drops the rest of that
//         line: it is not text);
//       - timeout: a byte arriving more than kFrameTimeout_us after the previous one ends the
//         partial frame first (text-like: given back; else dropped, counted as truncated).
//   * A sender therefore writes every frame as 0x00 <cobs> 0x00 in one burst, and a sender that
//     aborts a frame half-way writes a 0x00 before any text (or waits kFrameTimeout_us).
//   * The console's text reader drops a line that contains a byte outside printable ASCII, TAB
//     and CR (counted): the remains of a broken frame are never executed as a command.
#pragma once

#include <cstddef>
#include <cstdint>

namespace hinf::proto {

inline constexpr std::uint8_t kVersion = 1U;
inline constexpr std::size_t kHeaderBytes = 4U;
inline constexpr std::size_t kCrcBytes = 2U;
inline constexpr std::size_t kMaxPayload = 64U;
inline constexpr std::size_t kMaxFrameBytes = kHeaderBytes + kMaxPayload + kCrcBytes;  // decoded
// COBS adds one code byte per started 254-byte block (kMaxFrameBytes < 254: one byte).
inline constexpr std::size_t kMaxEncodedBytes = kMaxFrameBytes + kMaxFrameBytes / 254U + 1U;
// A frame as written: leading 0x00, COBS bytes, trailing 0x00.
inline constexpr std::size_t kMaxWireBytes = kMaxEncodedBytes + 2U;
// Inter-byte timeout of a partial frame (microseconds of the caller's clock): a frame is sent in
// one burst (at 115200 baud a byte takes 87 us), so a 10 ms gap means its sender stopped.
inline constexpr std::uint32_t kFrameTimeout_us = 10000U;
static_assert(kMaxPayload <= 255U, "the length field is one byte");

// CRC-16/CCITT-FALSE over n bytes, continuing from crc (0xFFFF to start). Modulo-2 arithmetic,
// uint16 (no overflow question: XOR and shifts only). 16-entry nibble table (32 bytes of flash).
std::uint16_t crc16_ccitt_false(const std::uint8_t* data, std::size_t n, std::uint16_t crc = 0xFFFFU);

// COBS encode n bytes into dst (capacity cap). Returns the encoded length (n + 1 + n / 254 at
// most, never a 0x00 byte in the output), or 0 when cap is too small (dst contents undefined).
std::size_t cobs_encode(const std::uint8_t* src, std::size_t n, std::uint8_t* dst, std::size_t cap);
// COBS decode n bytes (no delimiter) into dst (capacity cap). Returns the decoded length, or
// kCobsError for malformed input (a 0x00 byte, a code byte pointing past the end) or output
// that would exceed cap. Never reads src[n] or writes dst[cap].
inline constexpr std::size_t kCobsError = ~std::size_t{0};
std::size_t cobs_decode(const std::uint8_t* src, std::size_t n, std::uint8_t* dst, std::size_t cap);

// One frame with its header fields; payload[len..] is unspecified.
struct Frame {
  std::uint8_t version = 0U;
  std::uint8_t type = 0U;
  std::uint8_t seq = 0U;
  std::uint8_t len = 0U;
  std::uint8_t payload[kMaxPayload] = {};
};

// Writes 0x00 COBS(header payload crc) 0x00 into out (capacity cap). Returns the byte count, or
// 0 if len > kMaxPayload or cap is too small (then nothing usable was written).
std::size_t encode_frame(std::uint8_t type, std::uint8_t seq, const std::uint8_t* payload, std::size_t len,
                         std::uint8_t* out, std::size_t cap);

// Why a frame was dropped (index into RxCounters::rejected).
enum class Reject : std::uint8_t {
  cobs = 0U,       // malformed COBS
  truncated = 1U,  // fewer bytes than header + crc, or than the length field says, or a
                   // partial frame ended by the inter-byte timeout
  oversized = 2U,  // more than kMaxEncodedBytes before the closing 0x00 (not text-like), length field >
                   // kMaxPayload, or more bytes than the length field says
  crc = 3U,        // CRC mismatch
  version = 4U,    // CRC valid, version != kVersion (header available: an error reply is possible)
  count_ = 5U,
};
const char* reject_text(Reject r);

// Saturating counter increment (stops at 2^32 - 1; never wraps).
inline void count_sat(std::uint32_t& c) {
  if (c != 0xFFFFFFFFU) ++c;
}

struct RxCounters {
  std::uint32_t frames_ok = 0U;
  std::uint32_t rejected[static_cast<std::size_t>(Reject::count_)] = {};
};

// Streaming decoder and text/frame demultiplexer; feed it every received byte in order.
class FrameDecoder {
 public:
  enum class Event : std::uint8_t {
    text,         // the byte is console text (not 0x00): the caller's line reader takes it
    consumed,     // the byte belongs to a frame (or is a delimiter); nothing complete yet
    frame_start,  // a 0x00 in text mode: the caller discards its partial text line
    frame,        // a complete frame passed every check: frame() holds it
    rejected,     // a frame was dropped: last_reject() says why; for Reject::version, frame()
                  // holds the (CRC-valid) header so an error reply can quote type and seq. For
                  // Reject::oversized the decoder is back in text mode and this byte belongs to the
                  // dropped frame (the caller drops the rest of its text line)
    text_recovered,  // the partial frame was console text: the caller's line reader takes
                     // recovered() first, then this byte as text (a newline or a printable byte)
  };
  // now_us: the caller's clock in microseconds (wraps modulo 2^32; only differences are used).
  Event feed(std::uint8_t byte, std::uint32_t now_us);
  // The timeout without a byte: a partial frame whose last byte is more than kFrameTimeout_us old
  // ends now (text_recovered: the caller's line reader takes recovered(), no byte follows;
  // rejected: dropped, Reject::truncated); consumed when nothing is pending or not yet due.
  Event expire(std::uint32_t now_us);
  // The bytes given back by the last text_recovered (valid until the next feed()).
  const std::uint8_t* recovered() const { return enc_; }
  std::size_t recovered_len() const { return recovered_n_; }
  const Frame& frame() const { return frame_; }
  Reject last_reject() const { return last_reject_; }
  const RxCounters& counters() const { return counters_; }
  bool in_frame() const { return in_frame_; }
  void reset();

 private:
  Event finish();
  Event reject(Reject r);
  Event recover();
  std::uint8_t enc_[kMaxEncodedBytes] = {};
  std::size_t n_ = 0U;
  std::size_t recovered_n_ = 0U;
  std::uint32_t last_us_ = 0U;  // time of the last byte fed
  bool in_frame_ = false;
  bool text_like_ = true;       // every byte collected so far is console text
  Frame frame_{};
  Reject last_reject_ = Reject::cobs;
  RxCounters counters_{};
};

// Little-endian field helpers (bounded by the caller's length checks).
inline void put_u16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v & 0xFFU);
  p[1] = static_cast<std::uint8_t>(v >> 8U);
}
inline void put_u32(std::uint8_t* p, std::uint32_t v) {
  for (unsigned k = 0U; k < 4U; ++k) p[k] = static_cast<std::uint8_t>((v >> (8U * k)) & 0xFFU);
}
inline void put_i32(std::uint8_t* p, std::int32_t v) { put_u32(p, static_cast<std::uint32_t>(v)); }
inline std::uint16_t get_u16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8U)); }
inline std::uint32_t get_u32(const std::uint8_t* p) {
  return std::uint32_t{p[0]} | (std::uint32_t{p[1]} << 8U) | (std::uint32_t{p[2]} << 16U) | (std::uint32_t{p[3]} << 24U);
}
// Two's complement reinterpretation (well defined: the value is in range for int32).
inline std::int32_t get_i32(const std::uint8_t* p) {
  const std::uint32_t u = get_u32(p);
  return u < 0x80000000U ? static_cast<std::int32_t>(u) : -static_cast<std::int32_t>(~u) - 1;
}

}  // namespace hinf::proto
