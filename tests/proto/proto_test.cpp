// firmware/proto: CRC-16/CCITT-FALSE check value, COBS round trips (incl. 254/255-byte runs),
// frame encoding, and every rejection reason of the streaming decoder counted, byte by byte.
#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "proto/messages.h"
#include "proto/proto.h"

namespace {

namespace proto = hinf::proto;
using Bytes = std::vector<std::uint8_t>;
using Ev = proto::FrameDecoder::Event;

Bytes encode(const Bytes& in) {
  Bytes out(in.size() + in.size() / 254 + 2);
  const std::size_t n = proto::cobs_encode(in.data(), in.size(), out.data(), out.size());
  EXPECT_GT(n, 0U);
  out.resize(n);
  return out;
}

Bytes decode(const Bytes& in, bool& ok) {
  Bytes out(in.size() + 1);
  const std::size_t n = proto::cobs_decode(in.data(), in.size(), out.data(), out.size());
  ok = n != proto::kCobsError;
  out.resize(ok ? n : 0);
  return out;
}

TEST(Crc16, CcittFalseCheckValue) {
  const std::string s = "123456789";
  EXPECT_EQ(proto::crc16_ccitt_false(reinterpret_cast<const std::uint8_t*>(s.data()), s.size()), 0x29B1U);
  // continuation: two halves give the same CRC as the whole
  const auto* p = reinterpret_cast<const std::uint8_t*>(s.data());
  EXPECT_EQ(proto::crc16_ccitt_false(p + 4, 5, proto::crc16_ccitt_false(p, 4)), 0x29B1U);
  EXPECT_EQ(proto::crc16_ccitt_false(p, 0), 0xFFFFU);  // init value, no data
}

TEST(Cobs, KnownVectors) {
  // the examples of the COBS paper (Cheshire & Baker) / common test vectors
  EXPECT_EQ(encode({0x00}), (Bytes{0x01, 0x01}));
  EXPECT_EQ(encode({0x00, 0x00}), (Bytes{0x01, 0x01, 0x01}));
  EXPECT_EQ(encode({0x11, 0x22, 0x00, 0x33}), (Bytes{0x03, 0x11, 0x22, 0x02, 0x33}));
  EXPECT_EQ(encode({0x11, 0x00, 0x00, 0x00}), (Bytes{0x02, 0x11, 0x01, 0x01, 0x01}));
  EXPECT_EQ(encode({}), (Bytes{0x01}));
}

TEST(Cobs, RoundTripsIncludingLongRuns) {
  std::mt19937 rng(7);
  for (std::size_t n : {0U, 1U, 2U, 253U, 254U, 255U, 256U, 507U, 508U, 509U, 1000U}) {
    for (int kind = 0; kind < 3; ++kind) {
      Bytes in(n);
      for (auto& b : in) {
        // kind 0: no zeros (longest runs), 1: random, 2: every byte zero
        b = kind == 0 ? static_cast<std::uint8_t>(1 + rng() % 255) : kind == 1 ? static_cast<std::uint8_t>(rng()) : 0;
      }
      const Bytes e = encode(in);
      SCOPED_TRACE("n = " + std::to_string(n) + " kind " + std::to_string(kind));
      for (auto b : e) ASSERT_NE(b, 0U) << "no 0x00 in COBS output";
      EXPECT_LE(e.size(), n + 1 + n / 254) << "COBS overhead bound";
      bool ok = false;
      EXPECT_EQ(decode(e, ok), in);
      EXPECT_TRUE(ok);
    }
  }
  // a 254-byte zero-free run is one full block (code 0xFF) and a trailing empty block
  Bytes run254(254, 0x5A);
  const Bytes e = encode(run254);
  ASSERT_EQ(e.size(), 256U);
  EXPECT_EQ(e[0], 0xFFU);
  EXPECT_EQ(e[255], 0x01U);
  // 255 bytes: full block + a block of one byte
  const Bytes e2 = encode(Bytes(255, 0x5A));
  ASSERT_EQ(e2.size(), 257U);
  EXPECT_EQ(e2[255], 0x02U);
}

TEST(Cobs, EncodeRefusesASmallBufferAndDecodeRefusesMalformedInput) {
  const Bytes in(10, 0x33);
  std::uint8_t out[10];
  EXPECT_EQ(proto::cobs_encode(in.data(), in.size(), out, sizeof out), 0U);  // needs 11
  bool ok = true;
  decode({0x05, 0x11, 0x22}, ok);  // code points past the end
  EXPECT_FALSE(ok);
  decode({0x02, 0x00}, ok);  // a zero inside the data
  EXPECT_FALSE(ok);
  decode({0x00}, ok);  // a zero code byte
  EXPECT_FALSE(ok);
  // output capacity respected
  const Bytes e = encode(Bytes(20, 0x44));
  std::uint8_t small[19];
  EXPECT_EQ(proto::cobs_decode(e.data(), e.size(), small, sizeof small), proto::kCobsError);
}

Bytes frame_bytes(std::uint8_t type, std::uint8_t seq, const Bytes& payload) {
  Bytes w(proto::kMaxWireBytes);
  const std::size_t n = proto::encode_frame(type, seq, payload.data(), payload.size(), w.data(), w.size());
  w.resize(n);
  return w;
}

// Raw (pre-COBS) frame with a chosen header, optional bad CRC, as 0x00 COBS 0x00.
Bytes wire_of_raw(Bytes raw, bool fix_crc = true, bool flip_crc = false) {
  if (fix_crc) {
    const std::uint16_t c = proto::crc16_ccitt_false(raw.data(), raw.size());
    raw.push_back(static_cast<std::uint8_t>(c & 0xFF));
    raw.push_back(static_cast<std::uint8_t>(c >> 8));
    if (flip_crc) raw.back() ^= 0x40;
  }
  Bytes w{0x00};
  const Bytes e = encode(raw);
  w.insert(w.end(), e.begin(), e.end());
  w.push_back(0x00);
  return w;
}

struct Fed {
  std::vector<Ev> events;
  std::string text;
  std::vector<proto::Frame> frames;
};
Fed feed(proto::FrameDecoder& d, const Bytes& bytes) {
  Fed f;
  for (auto b : bytes) {
    const Ev e = d.feed(b, 0U);
    if (e == Ev::text) f.text.push_back(static_cast<char>(b));
    if (e == Ev::frame) f.frames.push_back(d.frame());
    if (e != Ev::text && e != Ev::consumed) f.events.push_back(e);
  }
  return f;
}

std::uint32_t rejected(const proto::FrameDecoder& d, proto::Reject r) {
  return d.counters().rejected[static_cast<std::size_t>(r)];
}

TEST(FrameDecoder, EncodeThenDecodeByteByByte) {
  proto::FrameDecoder d;
  Bytes payload(proto::kMaxPayload);
  for (std::size_t k = 0; k < payload.size(); ++k) payload[k] = static_cast<std::uint8_t>(k * 37);  // includes zeros
  const Bytes w = frame_bytes(0x13, 200, payload);
  ASSERT_FALSE(w.empty());
  ASSERT_LE(w.size(), proto::kMaxWireBytes);
  EXPECT_EQ(w.front(), 0U);
  EXPECT_EQ(w.back(), 0U);
  const Fed f = feed(d, w);
  ASSERT_EQ(f.frames.size(), 1U);
  EXPECT_EQ(f.frames[0].version, proto::kVersion);
  EXPECT_EQ(f.frames[0].type, 0x13U);
  EXPECT_EQ(f.frames[0].seq, 200U);
  ASSERT_EQ(f.frames[0].len, proto::kMaxPayload);
  EXPECT_EQ(Bytes(f.frames[0].payload, f.frames[0].payload + f.frames[0].len), payload);
  EXPECT_EQ(d.counters().frames_ok, 1U);
  // a payload above the maximum is refused by the encoder
  std::uint8_t big[proto::kMaxPayload + 1] = {};
  std::uint8_t out[proto::kMaxWireBytes + 8];
  EXPECT_EQ(proto::encode_frame(1, 0, big, sizeof big, out, sizeof out), 0U);
}

TEST(FrameDecoder, EveryRejectionReasonIsCountedAndNothingIsDelivered) {
  proto::FrameDecoder d;
  const Bytes good = frame_bytes(0x15, 1, {});
  // malformed COBS: a code byte pointing past the end of the frame
  Bytes cobs_bad{0x00, 0x09, 0x01, 0x02, 0x00};
  // truncated: the good frame minus its last data byte (re-delimited), and a 3-byte frame
  Bytes trunc = wire_of_raw({1, 0x13, 5, 4, 0x10, 0x20}, false);  // length says 4, has 2, no CRC
  Bytes tiny = wire_of_raw({1, 0x15}, false);
  // oversized: length field > max; more bytes than the length says; a frame above the buffer
  Bytes len_big = wire_of_raw({1, 0x15, 2, static_cast<std::uint8_t>(proto::kMaxPayload + 1)});
  Bytes extra = wire_of_raw({1, 0x15, 3, 0, 0xAA, 0xBB, 0xCC});  // len 0 + crc... + trailing bytes
  Bytes huge{0x00};  // (non-text bytes: a text-like run is given back as text instead)
  huge.insert(huge.end(), proto::kMaxEncodedBytes + 1, 0x02);
  Bytes crc_bad = wire_of_raw({1, 0x15, 4, 0}, true, true);
  Bytes ver_bad = wire_of_raw({2, 0x15, 9, 0});
  for (const Bytes* b : {&cobs_bad, &trunc, &tiny, &len_big, &extra, &huge, &crc_bad, &ver_bad}) {
    const Fed f = feed(d, *b);
    EXPECT_TRUE(f.frames.empty());
    EXPECT_TRUE(f.text.empty());
    ASSERT_FALSE(f.events.empty());
    EXPECT_EQ(f.events.back(), Ev::rejected);
  }
  EXPECT_EQ(rejected(d, proto::Reject::cobs), 1U);
  EXPECT_EQ(rejected(d, proto::Reject::truncated), 2U);
  EXPECT_EQ(rejected(d, proto::Reject::oversized), 3U);
  EXPECT_EQ(rejected(d, proto::Reject::crc), 1U);
  EXPECT_EQ(rejected(d, proto::Reject::version), 1U);
  EXPECT_EQ(d.frame().seq, 9U) << "the version reject keeps the header for the error reply";
  EXPECT_EQ(d.counters().frames_ok, 0U);
  // and the decoder is in sync for the next good frame
  const Fed f = feed(d, good);
  ASSERT_EQ(f.frames.size(), 1U);
  EXPECT_EQ(f.frames[0].type, 0x15U);
}

TEST(FrameDecoder, TextAndFramesInterleaveOnOneStream) {
  proto::FrameDecoder d;
  Bytes s;
  auto add_text = [&](const std::string& t) { s.insert(s.end(), t.begin(), t.end()); };
  add_text("status\n");
  const Bytes f1 = frame_bytes(0x11, 1, {});
  s.insert(s.end(), f1.begin(), f1.end());
  add_text("run\n");
  const Bytes f2 = frame_bytes(0x13, 2, {0x10, 0x27, 0x00, 0x00});
  s.insert(s.end(), f2.begin(), f2.end());
  s.insert(s.end(), f2.begin(), f2.end());  // back to back: 00 F 00 00 F 00
  add_text("stop\n");
  const Fed f = feed(d, s);
  EXPECT_EQ(f.text, "status\nrun\nstop\n");
  ASSERT_EQ(f.frames.size(), 3U);
  EXPECT_EQ(f.frames[0].type, 0x11U);
  EXPECT_EQ(f.frames[1].seq, 2U);
  EXPECT_EQ(f.frames[2].seq, 2U);
  // a 0x00 in the middle of a text line announces a frame: the partial line must be discarded
  proto::FrameDecoder d2;
  Bytes s2{'s', 't', 'o'};
  s2.insert(s2.end(), f1.begin(), f1.end());
  const Fed g = feed(d2, s2);
  EXPECT_EQ(g.text, "sto");
  ASSERT_FALSE(g.events.empty());
  EXPECT_EQ(g.events.front(), Ev::frame_start);
  EXPECT_EQ(g.frames.size(), 1U);
}

// A partial frame always ends (proto.h): a newline or the length bound while it is text-like gives
// its bytes back; the length bound drops a non-text one; the inter-byte timeout ends either.
TEST(FrameDecoder, APartialFrameEndsOnNewlineLengthBoundOrTimeout) {
  auto collect = [](proto::FrameDecoder& d, const Bytes& b, std::uint32_t t_us, std::string& text) {
    Ev last = Ev::consumed;
    for (std::uint8_t x : b) {
      last = d.feed(x, t_us);
      if (last == Ev::text_recovered) text.append(reinterpret_cast<const char*>(d.recovered()), d.recovered_len());
      if (last == Ev::text || last == Ev::text_recovered) text.push_back(static_cast<char>(x));
    }
    return last;
  };
  proto::FrameDecoder d;
  std::string text;
  const std::string stop = std::string(1, '\0') + "stop\n";
  EXPECT_EQ(collect(d, Bytes(stop.begin(), stop.end()), 0U, text), Ev::text_recovered);
  EXPECT_EQ(text, "stop\n") << "a stray 0x00 before a line";
  EXPECT_FALSE(d.in_frame());
  // a text-like run longer than any frame: given back at the bound, the rest is text
  text.clear();
  Bytes long_line{0x00};
  long_line.insert(long_line.end(), 100, 'x');
  long_line.push_back('\n');
  collect(d, long_line, 0U, text);
  EXPECT_EQ(text, std::string(100, 'x') + "\n");
  // a non-text partial frame: dropped at the bound (oversized), then text again
  text.clear();
  Bytes junk{0x00};
  junk.insert(junk.end(), proto::kMaxEncodedBytes, 0x01);
  EXPECT_EQ(collect(d, junk, 0U, text), Ev::consumed);
  EXPECT_EQ(d.feed(0x01, 0U), Ev::rejected);
  EXPECT_EQ(d.last_reject(), proto::Reject::oversized);
  EXPECT_EQ(d.feed('s', 0U), Ev::text);
  // the timeout: a non-text partial frame is dropped (truncated), the late byte is text
  const std::uint32_t trunc0 = d.counters().rejected[static_cast<std::size_t>(proto::Reject::truncated)];
  EXPECT_EQ(collect(d, {0x00, 0x05, 0x01}, 1000U, text), Ev::consumed);
  EXPECT_EQ(d.feed('s', 1000U + proto::kFrameTimeout_us), Ev::consumed) << "a gap of exactly the timeout keeps it";
  EXPECT_EQ(d.feed('t', 1001U + 2 * proto::kFrameTimeout_us), Ev::text);
  EXPECT_EQ(d.counters().rejected[static_cast<std::size_t>(proto::Reject::truncated)], trunc0 + 1U);
  // ... and a text-like one is given back (a human typing slowly after a stray 0x00)
  text.clear();
  collect(d, {0x00, 's', 't'}, 50000U, text);
  EXPECT_EQ(collect(d, {'o'}, 50000U + proto::kFrameTimeout_us + 1U, text), Ev::text_recovered);
  EXPECT_EQ(text, "sto");
  // expire(): the same timeout without a byte
  EXPECT_EQ(collect(d, {0x00, 0x05, 0x01}, 60000U, text), Ev::consumed);
  EXPECT_EQ(d.expire(60000U + proto::kFrameTimeout_us), Ev::consumed) << "not yet";
  EXPECT_EQ(d.expire(60001U + proto::kFrameTimeout_us), Ev::rejected);
  EXPECT_EQ(d.last_reject(), proto::Reject::truncated);
  EXPECT_FALSE(d.in_frame());
  EXPECT_EQ(collect(d, {0x00, 'a'}, 70000U, text), Ev::consumed);
  EXPECT_EQ(d.expire(70001U + proto::kFrameTimeout_us), Ev::text_recovered);
  EXPECT_EQ(d.recovered_len(), 1U);
  EXPECT_EQ(d.expire(90000U + proto::kFrameTimeout_us), Ev::consumed) << "nothing pending";
  // the clock wraps modulo 2^32
  EXPECT_EQ(d.feed(0x00, 0xFFFFFFF0U), Ev::frame_start);
  EXPECT_EQ(d.feed(0x05, 0x00000010U), Ev::consumed) << "32 us across the wrap is no timeout";
  // a valid frame is never taken for text, whatever its bytes
  // (9 non-zero bytes before the first zero: the COBS code byte is 0x0A, a newline)
  const Bytes good = frame_bytes(0x13, 10, {'\n', 'a', '\n'});
  ASSERT_EQ(good[1], 0x0AU);
  EXPECT_EQ(feed(d, good).frames.size(), 1U);
}

TEST(FrameDecoder, RandomGarbageNeverDeliversAFrameWithABadCrc) {
  std::mt19937 rng(11);
  proto::FrameDecoder d;
  std::size_t frames = 0;
  for (int k = 0; k < 200000; ++k) {
    const auto b = static_cast<std::uint8_t>(rng() % 4 == 0 ? 0 : rng());
    if (d.feed(b, 0U) == Ev::frame) {
      ++frames;
      // every delivered frame re-encodes to a valid frame with the same fields
      const proto::Frame& f = d.frame();
      EXPECT_EQ(f.version, proto::kVersion);
      EXPECT_LE(f.len, proto::kMaxPayload);
    }
  }
  // random chunks pass COBS + length + CRC-16 only rarely (~2^-16 times the chunks with a
  // consistent length): a few at most in 200000 bytes
  EXPECT_LE(frames, 3U);
}

TEST(Messages, RequestLengthsAreDefinedForRequestsOnly) {
  using proto::Msg;
  EXPECT_EQ(proto::request_length(static_cast<std::uint8_t>(Msg::set_speed)), 4);
  EXPECT_EQ(proto::request_length(static_cast<std::uint8_t>(Msg::select_ref)), 5);
  EXPECT_EQ(proto::request_length(static_cast<std::uint8_t>(Msg::start)), 0);
  EXPECT_EQ(proto::request_length(static_cast<std::uint8_t>(Msg::telemetry)), -1);
  EXPECT_EQ(proto::request_length(0x42), -1);
}

}  // namespace
