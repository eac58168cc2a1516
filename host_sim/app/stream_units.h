// The stream bridge's input side (stream_bridge.h), without sockets so it can be tested:
//  * UnitSplitter cuts one client's bytes into whole units, console lines and frames, with the
//    firmware's demultiplexing rule (firmware/proto/proto.h): a partial frame ends on a newline
//    in text-like input, on the length bound or after kFrameTimeout_us of silence. A line longer
//    than the firmware's (127 characters) is discarded whole, up to its newline, and reported, so
//    no unit of another client can ever land inside it.
//  * Arbiter gives the drive one controlling client at a time: the first client that sends a
//    command takes control until it disconnects; the others may read (id, status, the framed
//    get_* requests, set_telemetry) and may always stop (`stop`, the stop and emergency_stop
//    frames). A refused unit is answered to its sender only ("err <cmd>: ..." or an error frame
//    not_controller) and never reaches the firmware.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace hinf::sim {

struct StreamUnit {
  enum class Kind { line, frame } kind;
  std::vector<std::uint8_t> bytes;  // a line with its '\n'; a frame as 0x00 <cobs> 0x00
};

class UnitSplitter {
 public:
  static constexpr std::size_t kMaxLineChars = 127;  // the firmware console's line buffer

  // Feeds bytes received at now_us (a steady clock); calls unit(const StreamUnit&) for every
  // complete unit and answer(const char* line) for every unit it drops (a line too long, a partial
  // frame timed out: the firmware's answers), in order.
  template <class UnitSink, class AnswerSink>
  void feed(const std::uint8_t* p, std::size_t n, std::uint64_t now_us, UnitSink&& unit, AnswerSink&& answer) {
    for (std::size_t k = 0; k < n; ++k) step(p[k], now_us, unit, answer);
  }
  static constexpr const char* kTooLong = "err line too long (max 127 characters)\n";
  static constexpr const char* kFrameDropped = "err frame dropped: incomplete, no byte for 10 ms\n";

 private:
  enum class Mode { text, frame, discard_line, binary_tail };
  template <class UnitSink, class AnswerSink>
  void step(std::uint8_t b, std::uint64_t now_us, UnitSink& unit, AnswerSink& answer);
  static bool is_text(std::uint8_t b) { return (b >= 0x20 && b <= 0x7E) || b == '\t' || b == '\r'; }
  void to_line_from_frame() {  // a text-like partial frame: it is the start of a line
    line_.assign(frame_.begin(), frame_.end());
    frame_.clear();
    mode_ = Mode::text;
  }

  Mode mode_ = Mode::text;
  std::vector<std::uint8_t> line_, frame_;
  bool text_like_ = true;
  std::uint64_t last_us_ = 0;
};

// Whether a unit needs control of the drive (see the top of this file).
enum class UnitClass { read, stop, control };
UnitClass classify(const StreamUnit& u);
// The first word of a line (for the refusal text), at most 32 characters.
std::string first_word(const StreamUnit& u);
// The refusal of a unit from a client without control: a text line or an error frame.
std::vector<std::uint8_t> refusal(const StreamUnit& u);

class Arbiter {
 public:
  // True if client `id` may send this unit now (takes control when nobody has it).
  bool admit(int id, const StreamUnit& u) {
    const UnitClass c = classify(u);
    if (c != UnitClass::control) return true;
    if (owner_ < 0) owner_ = id;
    return owner_ == id;
  }
  void disconnected(int id) {
    if (owner_ == id) owner_ = -1;
  }
  int owner() const { return owner_; }

 private:
  int owner_ = -1;
};

// ---- UnitSplitter::step -----------------------------------------------------------------------
template <class UnitSink, class AnswerSink>
void UnitSplitter::step(std::uint8_t b, std::uint64_t now_us, UnitSink& unit, AnswerSink& answer) {
  constexpr std::uint64_t kFrameTimeout_us = 10000;  // firmware/proto/proto.h kFrameTimeout_us
  constexpr std::size_t kMaxEncoded = 71;            // firmware/proto/proto.h kMaxEncodedBytes
  const std::uint64_t gap = now_us - last_us_;
  last_us_ = now_us;
  if (mode_ == Mode::frame && gap > kFrameTimeout_us) {
    if (text_like_ && !frame_.empty() && b != 0) {
      to_line_from_frame();
    } else {
      if (!frame_.empty()) answer(kFrameDropped);
      frame_.clear();
      mode_ = Mode::text;
    }
  }
  switch (mode_) {
    case Mode::discard_line:
    case Mode::binary_tail:
      if (b == '\n') {
        if (mode_ == Mode::discard_line) answer(kTooLong);
        mode_ = Mode::text;
      } else if (b == 0 && mode_ == Mode::binary_tail) {
        mode_ = Mode::frame, frame_.clear(), text_like_ = true;
      } else if (b == 0) {  // the firmware would discard the partial line here too
        answer(kTooLong);
        mode_ = Mode::frame, frame_.clear(), text_like_ = true;
      }
      return;
    case Mode::text:
      if (b == 0) {  // the partial line is discarded (as the firmware does) and a frame starts
        line_.clear();
        mode_ = Mode::frame, frame_.clear(), text_like_ = true;
        return;
      }
      line_.push_back(b);
      if (b == '\n') {
        unit(StreamUnit{StreamUnit::Kind::line, line_});
        line_.clear();
      } else if (line_.size() > kMaxLineChars) {
        line_.clear();
        mode_ = Mode::discard_line;
      }
      return;
    case Mode::frame:
      if (b == 0) {
        if (frame_.empty()) return;  // leading delimiter
        std::vector<std::uint8_t> w{0};
        w.insert(w.end(), frame_.begin(), frame_.end());
        w.push_back(0);
        unit(StreamUnit{StreamUnit::Kind::frame, w});
        frame_.clear();
        mode_ = Mode::text;
        return;
      }
      if (text_like_ && ((b == '\n' && !frame_.empty()) || frame_.size() == kMaxEncoded)) {
        to_line_from_frame();
        return step(b, now_us, unit, answer);  // (now text mode; no second timeout: gap 0)
      }
      if (frame_.size() == kMaxEncoded) {  // the firmware drops it; the rest of its line is not text
        frame_.clear();
        mode_ = Mode::binary_tail;
        return;
      }
      text_like_ = text_like_ && (is_text(b) || (b == '\n' && frame_.empty()));
      frame_.push_back(b);
      return;
  }
}

}  // namespace hinf::sim
