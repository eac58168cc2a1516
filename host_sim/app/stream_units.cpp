// Unit classification and refusals of the stream bridge's arbiter (stream_units.h).
#include "stream_units.h"

#include "proto/messages.h"
#include "proto/proto.h"

namespace hinf::sim {
namespace {

namespace proto = hinf::proto;

// The frame of a frame unit, if it passes the framing checks.
bool decode(const StreamUnit& u, proto::Frame& f) {
  proto::FrameDecoder d;
  for (std::uint8_t b : u.bytes) {
    if (d.feed(b, 0U) == proto::FrameDecoder::Event::frame) {
      f = d.frame();
      return true;
    }
  }
  return false;
}

}  // namespace

std::string first_word(const StreamUnit& u) {
  std::string w;
  for (std::uint8_t b : u.bytes) {
    if (b == ' ' || b == '\t' || b == '\r' || b == '\n') {
      if (w.empty()) continue;
      break;
    }
    if (w.size() < 32) w.push_back(static_cast<char>(b));
  }
  return w;
}

UnitClass classify(const StreamUnit& u) {
  if (u.kind == StreamUnit::Kind::line) {
    const std::string w = first_word(u);
    if (w.empty() || w == "id" || w == "status") return UnitClass::read;
    if (w == "stop") return UnitClass::stop;
    return UnitClass::control;
  }
  proto::Frame f;
  if (!decode(u, f)) return UnitClass::read;  // the firmware drops it (counted): it cannot act
  switch (static_cast<proto::Msg>(f.type)) {
    case proto::Msg::get_info:
    case proto::Msg::get_status:
    case proto::Msg::get_params:
    case proto::Msg::get_counters:
    case proto::Msg::set_telemetry: return UnitClass::read;
    case proto::Msg::stop:
    case proto::Msg::emergency_stop: return UnitClass::stop;
    default: return UnitClass::control;
  }
}

std::vector<std::uint8_t> refusal(const StreamUnit& u) {
  if (u.kind == StreamUnit::Kind::line) {
    const std::string t = "err " + first_word(u) +
                          ": another client controls the drive (you may send id, status and stop)\n";
    return std::vector<std::uint8_t>(t.begin(), t.end());
  }
  proto::Frame f;
  decode(u, f);
  const std::uint8_t p[proto::kErrorLen] = {f.type, static_cast<std::uint8_t>(proto::ErrorCode::not_controller), 0U};
  std::uint8_t w[proto::kMaxWireBytes];
  const std::size_t n = proto::encode_frame(static_cast<std::uint8_t>(proto::Msg::error), f.seq, p, sizeof p, w, sizeof w);
  return std::vector<std::uint8_t>(w, w + n);
}

}  // namespace hinf::sim
