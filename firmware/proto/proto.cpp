// Framed protocol: CRC-16/CCITT-FALSE, COBS, frame encoder and the streaming decoder (proto.h).
#include "proto/proto.h"

namespace hinf::proto {
namespace {

// CRC-16/CCITT-FALSE nibble table: entry i = CRC register after shifting (i << 12) through the
// polynomial 0x1021 four times. Built at compile time (integer only).
struct NibbleTable {
  std::uint16_t v[16];
};
constexpr NibbleTable make_table() {
  NibbleTable t{};
  for (unsigned i = 0U; i < 16U; ++i) {
    unsigned c = i << 12U;
    for (int b = 0; b < 4; ++b) c = (c & 0x8000U) ? ((c << 1U) ^ 0x1021U) : (c << 1U);
    t.v[i] = static_cast<std::uint16_t>(c & 0xFFFFU);
  }
  return t;
}
constexpr NibbleTable kCrcTable = make_table();
static_assert(kCrcTable.v[1] == 0x1021U, "table entry 1 is the polynomial");

}  // namespace

// Modulo-2 arithmetic in uint16: XOR and shifts, no overflow (bits shifted out are the division).
std::uint16_t crc16_ccitt_false(const std::uint8_t* data, std::size_t n, std::uint16_t crc) {
  for (std::size_t k = 0U; k < n; ++k) {
    const unsigned b = data[k];
    unsigned c = crc;
    c = ((c << 4U) & 0xFFFFU) ^ kCrcTable.v[((c >> 12U) ^ (b >> 4U)) & 0xFU];
    c = ((c << 4U) & 0xFFFFU) ^ kCrcTable.v[((c >> 12U) ^ b) & 0xFU];
    crc = static_cast<std::uint16_t>(c);
  }
  return crc;
}

std::size_t cobs_encode(const std::uint8_t* src, std::size_t n, std::uint8_t* dst, std::size_t cap) {
  if (cap == 0U) return 0U;
  std::size_t code_pos = 0U;  // where the current block's code byte goes
  std::size_t out = 1U;
  unsigned code = 1U;  // 1 + bytes in the current block (<= 0xFF)
  for (std::size_t k = 0U; k < n; ++k) {
    if (src[k] == 0U) {
      dst[code_pos] = static_cast<std::uint8_t>(code);
      if (out >= cap) return 0U;
      code_pos = out++;
      code = 1U;
    } else {
      if (out >= cap) return 0U;
      dst[out++] = src[k];
      if (++code == 0xFFU) {  // a full block of 254 non-zero bytes: no implied zero after it
        dst[code_pos] = 0xFFU;
        if (out >= cap) return 0U;
        code_pos = out++;
        code = 1U;
      }
    }
  }
  dst[code_pos] = static_cast<std::uint8_t>(code);
  return out;
}

std::size_t cobs_decode(const std::uint8_t* src, std::size_t n, std::uint8_t* dst, std::size_t cap) {
  std::size_t i = 0U, o = 0U;
  while (i < n) {
    const unsigned code = src[i++];
    if (code == 0U) return kCobsError;
    const std::size_t run = code - 1U;
    if (run > n - i || run > cap - o) return kCobsError;  // points past the end / no room
    for (std::size_t k = 0U; k < run; ++k) {
      if (src[i + k] == 0U) return kCobsError;
      dst[o + k] = src[i + k];
    }
    i += run;
    o += run;
    if (code != 0xFFU && i < n) {  // the implied zero (none after the last block)
      if (o >= cap) return kCobsError;
      dst[o++] = 0U;
    }
  }
  return o;
}

std::size_t encode_frame(std::uint8_t type, std::uint8_t seq, const std::uint8_t* payload, std::size_t len,
                         std::uint8_t* out, std::size_t cap) {
  if (len > kMaxPayload || (len != 0U && payload == nullptr) || cap < 2U) return 0U;
  std::uint8_t raw[kMaxFrameBytes];
  raw[0] = kVersion;
  raw[1] = type;
  raw[2] = seq;
  raw[3] = static_cast<std::uint8_t>(len);
  for (std::size_t k = 0U; k < len; ++k) raw[kHeaderBytes + k] = payload[k];
  put_u16(raw + kHeaderBytes + len, crc16_ccitt_false(raw, kHeaderBytes + len));
  out[0] = 0U;
  const std::size_t m = cobs_encode(raw, kHeaderBytes + len + kCrcBytes, out + 1, cap - 2U);
  if (m == 0U) return 0U;
  out[1U + m] = 0U;
  return m + 2U;
}

const char* reject_text(Reject r) {
  switch (r) {
    case Reject::cobs: return "malformed COBS";
    case Reject::truncated: return "truncated";
    case Reject::oversized: return "oversized";
    case Reject::crc: return "CRC mismatch";
    case Reject::version: return "wrong protocol version";
    case Reject::count_: break;
  }
  return "unknown";
}

void FrameDecoder::reset() {
  n_ = 0U;
  recovered_n_ = 0U;
  in_frame_ = false;
  text_like_ = true;
}

FrameDecoder::Event FrameDecoder::reject(Reject r) {
  last_reject_ = r;
  count_sat(counters_.rejected[static_cast<std::size_t>(r)]);
  return Event::rejected;
}

// The collected bytes were console text after all: hand them back, return to text mode.
FrameDecoder::Event FrameDecoder::recover() {
  recovered_n_ = n_;
  n_ = 0U;
  in_frame_ = false;
  return Event::text_recovered;
}

namespace {
// Console text (the console's line reader accepts these and the newline).
bool is_text(std::uint8_t b) { return (b >= 0x20U && b <= 0x7EU) || b == '\t' || b == '\r'; }
}  // namespace

FrameDecoder::Event FrameDecoder::expire(std::uint32_t now_us) {
  if (!in_frame_ || now_us - last_us_ <= kFrameTimeout_us) return Event::consumed;
  if (n_ == 0U) {  // a lone delimiter: back to text mode, nothing to report
    in_frame_ = false;
    return Event::consumed;
  }
  if (text_like_) return recover();
  n_ = 0U;
  in_frame_ = false;
  return reject(Reject::truncated);
}

FrameDecoder::Event FrameDecoder::feed(std::uint8_t byte, std::uint32_t now_us) {
  const std::uint32_t gap_us = now_us - last_us_;  // modulo 2^32: right for gaps < 71 minutes
  last_us_ = now_us;
  if (in_frame_ && gap_us > kFrameTimeout_us) {  // the sender of this partial frame stopped
    if (text_like_ && n_ != 0U && byte != 0U) return recover();
    if (n_ != 0U) {
      last_reject_ = Reject::truncated;
      count_sat(counters_.rejected[static_cast<std::size_t>(Reject::truncated)]);
    }
    n_ = 0U;
    in_frame_ = false;
  }
  if (!in_frame_) {
    if (byte != 0U) return Event::text;
    in_frame_ = true;
    n_ = 0U;
    text_like_ = true;
    return Event::frame_start;
  }
  if (byte != 0U) {
    // (the first byte may be a COBS code byte 0x0A: a newline ends nothing there)
    if (text_like_ && ((byte == '\n' && n_ != 0U) || n_ == kMaxEncodedBytes)) return recover();
    if (n_ == kMaxEncodedBytes) {  // longer than any frame: drop it, back to text mode
      n_ = 0U;
      in_frame_ = false;
      return reject(Reject::oversized);
    }
    text_like_ = text_like_ && (is_text(byte) || (byte == '\n' && n_ == 0U));
    enc_[n_++] = byte;
    return Event::consumed;
  }
  if (n_ == 0U) return Event::consumed;  // leading delimiter / empty frame
  in_frame_ = false;
  return finish();
}

FrameDecoder::Event FrameDecoder::finish() {
  const std::size_t n = n_;
  n_ = 0U;
  // n <= kMaxEncodedBytes, so the decoded size (<= n - 1) fits kMaxFrameBytes: a decode error
  // is malformed COBS, never a full buffer.
  std::uint8_t raw[kMaxFrameBytes];
  const std::size_t m = cobs_decode(enc_, n, raw, sizeof raw);
  if (m == kCobsError) return reject(Reject::cobs);
  if (m < kHeaderBytes + kCrcBytes) return reject(Reject::truncated);
  const std::size_t len = raw[3];
  if (len > kMaxPayload) return reject(Reject::oversized);
  const std::size_t expect = kHeaderBytes + len + kCrcBytes;
  if (m < expect) return reject(Reject::truncated);
  if (m > expect) return reject(Reject::oversized);
  if (crc16_ccitt_false(raw, kHeaderBytes + len) != get_u16(raw + kHeaderBytes + len)) return reject(Reject::crc);
  frame_.version = raw[0];
  frame_.type = raw[1];
  frame_.seq = raw[2];
  frame_.len = static_cast<std::uint8_t>(len);
  for (std::size_t k = 0U; k < len; ++k) frame_.payload[k] = raw[kHeaderBytes + k];
  if (frame_.version != kVersion) return reject(Reject::version);
  count_sat(counters_.frames_ok);
  return Event::frame;
}

}  // namespace hinf::proto
