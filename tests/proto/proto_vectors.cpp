// Cross-check helper for the Python codec (tools/hinfproto.py), run by tests/proto/test_hinfproto.py:
//   proto_vectors emit     prints fixed vectors: "crc <data hex> <crc hex>" and
//                          "frame <type> <seq> <payload hex or -> <wire hex>" (firmware encoder)
//   proto_vectors decode   reads one hex string per line from stdin (any bytes, frames or not),
//                          feeds them all, in order, to ONE firmware FrameDecoder and prints one
//                          line per event: "frame <type> <seq> <payload hex or ->",
//                          "reject <reason index>", "text <byte hex>", "start".
#include "config/exit_codes.h"
#include "drive/state.h"
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "proto/proto.h"

namespace {

namespace proto = hinf::proto;

std::string hex(const std::uint8_t* p, std::size_t n) {
  static const char* d = "0123456789abcdef";
  std::string s;
  for (std::size_t k = 0; k < n; ++k) {
    s.push_back(d[p[k] >> 4]);
    s.push_back(d[p[k] & 15]);
  }
  return s.empty() ? "-" : s;
}

std::vector<std::uint8_t> unhex(const std::string& s) {
  std::vector<std::uint8_t> b;
  for (std::size_t k = 0; k + 1 < s.size(); k += 2) b.push_back(static_cast<std::uint8_t>(std::stoul(s.substr(k, 2), nullptr, 16)));
  return b;
}

void emit() {
  const std::string check = "123456789";
  const auto* c = reinterpret_cast<const std::uint8_t*>(check.data());
  std::printf("crc %s %04x\n", hex(c, check.size()).c_str(), proto::crc16_ccitt_false(c, check.size()));
  struct V {
    std::uint8_t type, seq;
    std::vector<std::uint8_t> payload;
  };
  std::vector<V> vs = {{0x10, 0, {}},
                       {0x13, 1, {0x10, 0x27, 0x00, 0x00}},
                       {0x14, 255, {0x03, 0x00, 0x00, 0x00, 0x80}},
                       {0x17, 7, {0x00, 0x00}},
                       {0xC0, 42, std::vector<std::uint8_t>(42, 0x00)},
                       {0xFF, 3, {0x13, 0x04, 0x00}}};
  std::vector<std::uint8_t> ramp(proto::kMaxPayload);
  for (std::size_t k = 0; k < ramp.size(); ++k) ramp[k] = static_cast<std::uint8_t>(k * 29 + 1);
  vs.push_back({0x42, 128, ramp});
  vs.push_back({0x01, 9, std::vector<std::uint8_t>(proto::kMaxPayload, 0xFF)});
  for (const V& v : vs) {
    std::uint8_t w[proto::kMaxWireBytes];
    const std::size_t n = proto::encode_frame(v.type, v.seq, v.payload.data(), v.payload.size(), w, sizeof w);
    std::printf("frame %u %u %s %s\n", v.type, v.seq, hex(v.payload.data(), v.payload.size()).c_str(), hex(w, n).c_str());
  }
}

void decode() {
  proto::FrameDecoder d;
  std::string line;
  while (std::getline(std::cin, line)) {
    for (std::uint8_t b : unhex(line)) {
      switch (d.feed(b, 0U)) {
        case proto::FrameDecoder::Event::text: std::printf("text %02x\n", b); break;
        case proto::FrameDecoder::Event::consumed: break;
        case proto::FrameDecoder::Event::frame_start: std::printf("start\n"); break;
        case proto::FrameDecoder::Event::frame:
          std::printf("frame %u %u %s\n", d.frame().type, d.frame().seq, hex(d.frame().payload, d.frame().len).c_str());
          break;
        case proto::FrameDecoder::Event::rejected: std::printf("reject %u\n", static_cast<unsigned>(d.last_reject())); break;
        case proto::FrameDecoder::Event::text_recovered:
          std::printf("recover %s\n", d.recovered_len() ? hex(d.recovered(), d.recovered_len()).c_str() : "-");
          std::printf("text %02x\n", b);
          break;
      }
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "";
  if (mode == "emit") {
    emit();
  } else if (mode == "decode") {
    decode();
  } else if (mode == "faults") {  // the firmware's fault table (drive/state.h): "fault <code> <name> <text>"
    for (std::uint8_t k = 0U; k < hinf::drive::kFaultCodeCount; ++k) {
      const auto f = static_cast<hinf::drive::FaultCode>(k);
      std::printf("fault %u %s %s\n", static_cast<unsigned>(k), hinf::drive::fault_name(f), hinf::drive::fault_text(f));
    }
  } else {
    const bool help = mode == "--help" || mode == "-h";
    std::fprintf(help ? stdout : stderr,
                 "usage: proto_vectors emit|decode|faults\n"
                 "  emit    print the C++ codec's frames and CRCs for tests/proto/test_hinfproto.py\n"
                 "  decode  decode hex lines from stdin with the firmware's decoder, one event per line\n"
                 "  faults  print the firmware's fault table (code, name, text)\n"
                 "exit status (host_sim/README.md): 0 ok; 2 usage error.\n");
    return help ? hinf::exit_code::ok : hinf::exit_code::usage;
  }
  return hinf::exit_code::ok;
}
