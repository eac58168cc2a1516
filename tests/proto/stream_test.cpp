// The command stream cannot go deaf and streamed commands behave (issue 14, parts 2, 4, 5): the
// firmware application on the fake HAL of tests/unit, fed byte by byte through its HAL stream.
//  * a stray 0x00 (or any partial frame) ends on a newline in text-like input, on the length
//    bound or on the inter-byte timeout, and the next command is answered and executed;
//  * any valid frame refreshes the command keep-alive; the framed keep-alive and emergency stop;
//  * a speed target streamed every period keeps its plan; a moving target replans from the
//    present speed and acceleration without a jump.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "app/app_state.h"
#include "app/frames.h"
#include "drive/setpoint.h"
#include "fake_hal.h"
#include "hal/hal.h"
#include "proto/messages.h"
#include "proto/proto.h"

namespace {

namespace app = hinf::app;
namespace proto = hinf::proto;
using app::DriveState;
using app::FaultCode;
using proto::Msg;
using Bytes = std::vector<std::uint8_t>;

DriveState state() { return static_cast<DriveState>(app::app().drive.shared.state_published.load()); }
FaultCode fault() { return static_cast<FaultCode>(app::app().drive.shared.fault.load()); }
// One PWM period: the ISR, then one main-loop step; the fake clock advances by 50 us.
void period(int n = 1) {
  for (int k = 0; k < n; ++k) {
    fake_hal::s().now_us += 50U;
    app::isr_adc_eoc();
    app::background();
  }
}
void push(const Bytes& b) {
  for (auto x : b) fake_hal::s().rx.push_back(x);
}
Bytes frame(Msg type, std::uint8_t seq, const Bytes& payload = {}) {
  Bytes w(proto::kMaxWireBytes);
  w.resize(proto::encode_frame(static_cast<std::uint8_t>(type), seq, payload.data(), payload.size(), w.data(), w.size()));
  return w;
}
// Text lines the firmware wrote since the last call (frames skipped by a host's decoder).
std::vector<std::string> lines() {
  std::vector<std::string> out;
  proto::FrameDecoder d;
  std::string line;
  for (char c : fake_hal::s().tx) {
    if (d.feed(static_cast<std::uint8_t>(c), 0U) != proto::FrameDecoder::Event::text) continue;
    if (c == '\n') {
      out.push_back(line);
      line.clear();
    } else {
      line.push_back(c);
    }
  }
  fake_hal::s().tx.clear();
  return out;
}
// Frames the firmware wrote since the last call.
std::vector<proto::Frame> frames() {
  std::vector<proto::Frame> out;
  proto::FrameDecoder d;
  for (char c : fake_hal::s().tx)
    if (d.feed(static_cast<std::uint8_t>(c), 0U) == proto::FrameDecoder::Event::frame) out.push_back(d.frame());
  fake_hal::s().tx.clear();
  return out;
}
std::vector<std::string> cmd(const std::string& line) {
  fake_hal::send(line);
  app::background();
  return lines();
}

class Stream : public ::testing::Test {
 protected:
  void SetUp() override {
    fake_hal::reset();
    app::init();
    lines();
  }
  // RUN with the zero reference (offset calibration, alignment, then RUN).
  void to_run() {
    ASSERT_EQ(cmd("ref zero").at(0), "ok ref zero");
    ASSERT_EQ(cmd("run").at(0), "ok run");
    period(1 + (1 << hinf::drive::kOffsetLog2Periods) + static_cast<int>(hinf::drive::kRunStartPeriod));
    ASSERT_EQ(state(), DriveState::run);
    lines();
  }
};

// ---- part 2: a partial frame always ends -------------------------------------------------------

TEST_F(Stream, StrayZeroThenACommandLineIsAnsweredAndExecuted) {
  to_run();
  push({0x00});  // a stray delimiter (line noise, a client that aborted a frame)
  const std::vector<std::string> r = cmd("stop");
  ASSERT_EQ(r.size(), 1U) << "the console went deaf after one 0x00";
  EXPECT_EQ(r[0], "ok stop");
  period();
  EXPECT_EQ(state(), DriveState::stop);
  // the same with a partial text line before the 0x00: that line is dropped, the next one runs
  push({'r', 'u', 0x00});
  EXPECT_EQ(cmd("status").at(0).rfind("ok status", 0), 0U);
}

TEST_F(Stream, PartialBinaryFrameEndsOnTheInterByteTimeout) {
  to_run();
  push({0x00, 0x05, 0x01, 0x11});  // the start of a frame whose sender stopped
  app::background();
  lines();
  period(static_cast<int>(proto::kFrameTimeout_us / 50U));
  EXPECT_TRUE(lines().empty()) << "not before the timeout";
  period(2);
  const std::vector<std::string> dropped = lines();
  ASSERT_EQ(dropped.size(), 1U) << "the main loop ends it when the timeout passes, and says so";
  EXPECT_EQ(dropped[0], "err frame dropped: incomplete, no byte for 10 ms");
  const std::vector<std::string> r = cmd("stop");
  ASSERT_EQ(r.size(), 1U) << "a partial frame kept the console deaf past the timeout";
  EXPECT_EQ(r[0], "ok stop");
  // a text-like one is given back to the console at the timeout: its line goes on
  push({0x00, 's', 't'});
  app::background();
  period(static_cast<int>(proto::kFrameTimeout_us / 50U) + 2);
  EXPECT_EQ(cmd("atus").at(0).rfind("ok status", 0), 0U);
}

TEST_F(Stream, PartialBinaryFrameEndsOnTheLengthBound) {
  to_run();
  Bytes junk{0x00};
  junk.insert(junk.end(), 300, 0x01);  // no delimiter ever: longer than any frame
  push(junk);
  // at once (no time passes): the length bound ends the frame; the remains are one binary line
  const std::vector<std::string> r = cmd("\nstop");
  ASSERT_EQ(r.size(), 2U) << "an endless frame kept the console deaf";
  EXPECT_EQ(r[0], "err line dropped: it holds a byte that is not console text") << "the remains, answered";
  EXPECT_EQ(r[1], "ok stop");
}

TEST_F(Stream, FramesStillWorkAfterTheRecoveries) {
  push({0x00});
  cmd("id");
  push(frame(Msg::get_info, 9));
  app::background();
  const std::vector<proto::Frame> f = frames();
  ASSERT_EQ(f.size(), 1U);
  EXPECT_EQ(f[0].type, static_cast<std::uint8_t>(Msg::get_info) | proto::kResponseBit);
  EXPECT_EQ(f[0].seq, 9U);
}

// ---- part 4: the keep-alive ----------------------------------------------------------------------

TEST_F(Stream, AnyValidFrameRefreshesTheKeepAlive) {
  to_run();
  ASSERT_EQ(cmd("keepalive 20").at(0), "ok keepalive 20 ms");
  for (int k = 0; k < 2000; ++k) {  // 100 ms, a status frame every 1 ms, no console traffic
    if (k % 20 == 0) push(frame(Msg::get_status, static_cast<std::uint8_t>(k)));
    period();
  }
  EXPECT_EQ(fault(), FaultCode::none) << "a client polling with frames tripped command_timeout";
  EXPECT_EQ(state(), DriveState::run);
}

TEST_F(Stream, FramedKeepAliveSetsTheTimeoutAndTheFramedEmergencyStopStops) {
  to_run();
  Bytes ms(2);
  proto::put_u16(ms.data(), 5);
  push(frame(Msg::keepalive, 1, ms));
  app::background();
  std::vector<proto::Frame> f = frames();
  ASSERT_EQ(f.size(), 1U);
  EXPECT_EQ(f[0].type, static_cast<std::uint8_t>(Msg::keepalive) | proto::kResponseBit);
  proto::put_u16(ms.data(), 60001);
  push(frame(Msg::keepalive, 2, ms));
  app::background();
  f = frames();
  ASSERT_EQ(f.size(), 1U);
  EXPECT_EQ(f[0].type, static_cast<std::uint8_t>(Msg::error));
  EXPECT_EQ(f[0].payload[1], static_cast<std::uint8_t>(proto::ErrorCode::out_of_range));
  int periods = 0;
  while (fault() == FaultCode::none && periods < 1000) period(), ++periods;
  EXPECT_EQ(fault(), FaultCode::command_timeout) << "5 ms set by the frame";
  EXPECT_NEAR(periods, 100, 3) << "5 ms = 100 periods after the keep-alive frame";
  // emergency stop: from RUN, gates off at the next period, a waiting speed command dropped
  SetUp();
  to_run();
  app::app().speed_cmd_pending = true;  // as if the plan double buffer were still busy
  push(frame(Msg::emergency_stop, 3));
  app::background();
  f = frames();
  ASSERT_EQ(f.size(), 1U);
  EXPECT_EQ(f[0].type, static_cast<std::uint8_t>(Msg::emergency_stop) | proto::kResponseBit);
  EXPECT_FALSE(app::app().speed_cmd_pending);
  app::isr_adc_eoc();
  EXPECT_EQ(state(), DriveState::stop);
  EXPECT_FALSE(fake_hal::s().gates);
}

// ---- part 5: streaming a speed setpoint ------------------------------------------------------------

// omega* (Q15.16 rad/s) of the period just run.
std::int32_t w_ref() { return app::app().drive.record.control.w_ref_Q16; }

// 0.1 s in RUN with `speed rad_s 19` sent once, or every `every` periods (0: once). (Below the
// stall detector's 20 rad/s: the fake HAL's rotor never turns.)
std::vector<std::int32_t> stream_speed(int every) {
  fake_hal::reset();
  app::init();
  lines();
  cmd("ref zero");
  cmd("run");
  period(1 + (1 << hinf::drive::kOffsetLog2Periods) + static_cast<int>(hinf::drive::kRunStartPeriod));
  std::vector<std::int32_t> w;
  for (int k = 0; k < 2000; ++k) {
    if (k == 0 || (every > 0 && k % every == 0)) fake_hal::send("speed rad_s 19");
    period();
    w.push_back(w_ref());
  }
  EXPECT_EQ(fault(), FaultCode::none);
  return w;
}

TEST_F(Stream, AnUnchangedStreamedTargetKeepsThePlan) {
  const std::vector<std::int32_t> once = stream_speed(0);
  // one command: the target within 0.1 s (a_max 1000 rad/s^2), to the planner's slope resolution
  EXPECT_NEAR(once.back(), 19 << 16, 4);
  for (int every : {1, 20}) {
    const std::vector<std::int32_t> s = stream_speed(every);
    EXPECT_EQ(s, once) << "the same target sent every " << every << " periods changed the reference (reached "
                       << s.back() / 65536.0 << " rad/s after 0.1 s instead of " << once.back() / 65536.0 << ")";
  }
}

TEST_F(Stream, AMovingTargetReplansFromThePresentSpeedAndAcceleration) {
  to_run();
  // the target climbs 0.15 rad/s every millisecond (150 rad/s^2, below the acceleration limit;
  // to 15 rad/s, below the stall detector's 20 rad/s: the fake HAL's rotor never turns)
  std::vector<std::int32_t> w;
  for (int k = 0; k < 2000; ++k) {
    if (k % 20 == 0) {
      const int target_mrad = 150 * (k / 20 + 1);
      fake_hal::send("speed rad_s " + std::to_string(target_mrad / 1000) + "." + std::to_string(1000 + target_mrad % 1000).substr(1));
    }
    period();
    w.push_back(w_ref());
  }
  for (const std::string& l : lines()) EXPECT_EQ(l, "ok speed");
  // Limits of the default `limits` (1000 rad/s^2, 1e5 rad/s^3) per period at 20 kHz, in Q16:
  // |dw| <= a_max Ts = 3277 LSB, |d2w| <= j_max Ts^2 = 16.4 LSB; + 3 LSB for the rounding of each
  // sample to Q16 (0.5 LSB each, three samples in a second difference, and one for the plan's
  // slope resolution).
  for (std::size_t k = 2; k < w.size(); ++k) {
    const std::int64_t d1 = std::int64_t{w[k]} - w[k - 1], d2 = d1 - (std::int64_t{w[k - 1]} - w[k - 2]);
    ASSERT_LE(std::llabs(d1), 3277 + 3) << "period " << k;
    ASSERT_LE(std::llabs(d2), 16 + 3) << "acceleration jump at period " << k;
  }
  // It follows: the target is 15 rad/s at the end; a ramp at 150 rad/s^2 lags by the 2 ms plan
  // lead and the jerk-limited build-up of the acceleration (1.5 a / j = 2.3 ms): about 1 rad/s.
  EXPECT_GT(w.back(), 13 << 16) << "reached " << w.back() / 65536.0 << " rad/s (target 15)";
  EXPECT_LE(w.back(), 15 << 16);
  EXPECT_EQ(fault(), FaultCode::none);
}

}  // namespace
