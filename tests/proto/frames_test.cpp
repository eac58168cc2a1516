// The framed front end of the firmware application (firmware/app/frames.cpp) on the fake HAL of
// tests/unit: command effects on the Drive (the same as the ASCII console's), error replies with
// their codes, rejected frames never acted on, ASCII and frames interleaved on one stream, and
// telemetry at the configured rate (and off).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "app/app_state.h"
#include "app/frames.h"
#include "app/params.h"
#include "board/board_config.h"
#include "fake_hal.h"
#include "hal/hal.h"
#include "motor/motor_config.h"
#include "proto/messages.h"
#include "proto/proto.h"

namespace {

namespace app = hinf::app;
namespace proto = hinf::proto;
using app::DriveState;
using proto::Msg;
using Bytes = std::vector<std::uint8_t>;

DriveState state() { return static_cast<DriveState>(app::app().drive.shared.state_published.load()); }
void isr(int n = 1) {
  for (int k = 0; k < n; ++k) app::isr_adc_eoc();
}

struct Rx {
  std::vector<proto::Frame> frames;
  std::vector<std::string> lines;
};
// Everything the firmware wrote since the last call, split into frames and text lines by the
// same decoder a host uses.
Rx take() {
  Rx r;
  proto::FrameDecoder d;
  std::string line;
  for (char c : fake_hal::s().tx) {
    const auto b = static_cast<std::uint8_t>(c);
    const auto e = d.feed(b, 0U);
    if (e == proto::FrameDecoder::Event::frame) r.frames.push_back(d.frame());
    if (e == proto::FrameDecoder::Event::text) {
      if (c == '\n') {
        r.lines.push_back(line);
        line.clear();
      } else {
        line.push_back(c);
      }
    }
  }
  fake_hal::s().tx.clear();
  return r;
}

void push(const Bytes& b) {
  for (auto x : b) fake_hal::s().rx.push_back(x);
}
Bytes frame(Msg type, std::uint8_t seq, const Bytes& payload = {}) {
  Bytes w(proto::kMaxWireBytes);
  w.resize(proto::encode_frame(static_cast<std::uint8_t>(type), seq, payload.data(), payload.size(), w.data(), w.size()));
  return w;
}
Bytes i32(std::int32_t v) {
  Bytes b(4);
  proto::put_i32(b.data(), v);
  return b;
}
Bytes u16(std::uint16_t v) {
  Bytes b(2);
  proto::put_u16(b.data(), v);
  return b;
}
Bytes ref(proto::RefProfile p, std::int32_t arg) {
  Bytes b{static_cast<std::uint8_t>(p)};
  const Bytes a = i32(arg);
  b.insert(b.end(), a.begin(), a.end());
  return b;
}

// Sends one request frame, runs the main loop, returns the single reply frame. A status reply
// waits for the ISR's next snapshot: then one ISR period and one more main-loop step.
proto::Frame request(Msg type, std::uint8_t seq, const Bytes& payload = {}) {
  push(frame(type, seq, payload));
  app::background();
  if (type == Msg::get_status) {
    EXPECT_TRUE(fake_hal::s().tx.empty()) << "the status reply waits for the ISR snapshot";
    app::isr_adc_eoc();
    app::background();
  }
  const Rx r = take();
  EXPECT_EQ(r.frames.size(), 1U);
  EXPECT_TRUE(r.lines.empty());
  return r.frames.empty() ? proto::Frame{} : r.frames[0];
}
void expect_ok(const proto::Frame& f, Msg req, std::uint8_t seq) {
  EXPECT_EQ(f.type, static_cast<std::uint8_t>(req) | proto::kResponseBit);
  EXPECT_EQ(f.seq, seq);
}
void expect_error(const proto::Frame& f, Msg req, std::uint8_t seq, proto::ErrorCode code) {
  ASSERT_EQ(f.type, static_cast<std::uint8_t>(Msg::error));
  EXPECT_EQ(f.seq, seq);
  ASSERT_EQ(f.len, proto::kErrorLen);
  EXPECT_EQ(f.payload[0], static_cast<std::uint8_t>(req));
  EXPECT_EQ(f.payload[1], static_cast<std::uint8_t>(code));
}

std::uint32_t counter(int index) {
  const proto::Frame f = request(Msg::get_counters, 250);
  EXPECT_EQ(f.len, proto::kCountersLen);
  return proto::get_u32(f.payload + 4 * index);
}
// counters reply layout (README): 0 frames_ok, 1 cobs, 2 truncated, 3 oversized, 4 crc, 5 version,
// 6 unknown_type, 7 bad_length, 8 out_of_range, 9 bad_state, 10 plan_failed, 11 binary_lines,
// 12 tx_short, 13 telemetry overruns
enum { kOk = 0, kCobs, kTrunc, kOver, kCrc, kVer, kUnknown, kLen, kRange, kState, kPlan, kBinary, kTxShort, kOverrun };

class Frames : public ::testing::Test {
 protected:
  void SetUp() override {
    fake_hal::reset();
    app::init();
    take();
  }
  void to_run() {
    expect_ok(request(Msg::select_ref, 1, ref(proto::RefProfile::zero, 0)), Msg::select_ref, 1);
    expect_ok(request(Msg::start, 2), Msg::start, 2);
    isr(1 + (1 << hinf::drive::kOffsetLog2Periods) + static_cast<int>(hinf::drive::kRunStartPeriod));
    ASSERT_EQ(state(), DriveState::run);
  }
};

TEST_F(Frames, StartStopClearActOnTheDriveLikeTheConsole) {
  to_run();
  EXPECT_TRUE(fake_hal::s().gates);
  // start while running: refused with the state as detail, nothing changes
  const proto::Frame e = request(Msg::start, 3);
  expect_error(e, Msg::start, 3, proto::ErrorCode::bad_state);
  EXPECT_EQ(e.payload[2], static_cast<std::uint8_t>(DriveState::run));
  expect_ok(request(Msg::stop, 4), Msg::stop, 4);
  EXPECT_TRUE(app::app().drive.shared.req_stop.load()) << "the same request flag as ASCII `stop`";
  isr();
  EXPECT_EQ(state(), DriveState::stop);
  EXPECT_FALSE(fake_hal::s().gates);
  isr(static_cast<int>(hinf::drive::kStopPeriods));
  EXPECT_EQ(state(), DriveState::idle);
  // fault, clear through a frame
  fake_hal::s().break_latched = true;
  isr();
  ASSERT_EQ(state(), DriveState::fault);
  app::background();
  take();  // the ASCII fault report
  expect_error(request(Msg::start, 5), Msg::start, 5, proto::ErrorCode::bad_state);
  expect_ok(request(Msg::clear_faults, 6), Msg::clear_faults, 6);
  isr();
  EXPECT_EQ(state(), DriveState::idle);
  // status reply fields
  const proto::Frame st = request(Msg::get_status, 7);
  expect_ok(st, Msg::get_status, 7);
  ASSERT_EQ(st.len, proto::kStatusLen);
  EXPECT_EQ(st.payload[0], static_cast<std::uint8_t>(DriveState::idle));
  EXPECT_EQ(st.payload[1], 0U);
}

// The same command sequence through the console and through frames gives the same reference,
// period by period (one executor).
TEST_F(Frames, SpeedCommandGivesTheSameReferenceAsTheConsole) {
  auto run_sequence = [](bool framed) {
    fake_hal::reset();
    app::init();
    take();
    if (framed) {
      request(Msg::set_speed, 1, i32(20000));  // idle: constant reference 20 rad/s
      request(Msg::start, 2);
    } else {
      fake_hal::send("speed rad_s 20");
      fake_hal::send("run");
      app::background();
      take();
    }
    std::vector<std::int32_t> w;
    for (int k = 0; k < 12000; ++k) {
      if (k == 9000) {
        if (framed) {
          push(frame(Msg::set_speed, 3, i32(-35500)));
        } else {
          fake_hal::send("speed rad_s -35.5");
        }
      }
      isr();
      app::background();
      w.push_back(fake_hal::probe(hinf::hal::Probe::omega_ref_mrad_s));
    }
    take();
    return w;
  };
  const std::vector<std::int32_t> a = run_sequence(false), b = run_sequence(true);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a, b);
  EXPECT_EQ(a[8999], 20000) << "the first move reached 20 rad/s";
  EXPECT_EQ(a.back(), -35500) << "the second move reached -35.5 rad/s";
}

TEST_F(Frames, ErrorRepliesCarryTheirCodeAndNothingIsActedOn) {
  // unknown type, wrong length, out of range values
  expect_error(request(static_cast<Msg>(0x42), 10), static_cast<Msg>(0x42), 10, proto::ErrorCode::unknown_type);
  expect_error(request(Msg::telemetry, 11), Msg::telemetry, 11, proto::ErrorCode::unknown_type);  // not a request
  expect_error(request(Msg::set_speed, 12, {1, 2}), Msg::set_speed, 12, proto::ErrorCode::bad_length);
  expect_error(request(Msg::start, 13, {0}), Msg::start, 13, proto::ErrorCode::bad_length);
  expect_error(request(Msg::set_speed, 14, i32(proto::kMaxSpeed_mrad_s + 1)), Msg::set_speed, 14, proto::ErrorCode::out_of_range);
  expect_error(request(Msg::set_speed, 15, i32(INT32_MIN)), Msg::set_speed, 15, proto::ErrorCode::out_of_range);
  expect_error(request(Msg::set_telemetry, 16, u16(5)), Msg::set_telemetry, 16, proto::ErrorCode::out_of_range);
  expect_error(request(Msg::select_ref, 17, ref(static_cast<proto::RefProfile>(9), 0)), Msg::select_ref, 17,
               proto::ErrorCode::out_of_range);
  expect_error(request(Msg::select_ref, 18, ref(proto::RefProfile::zero, 1)), Msg::select_ref, 18, proto::ErrorCode::out_of_range);
  expect_error(request(Msg::select_ref, 19, ref(proto::RefProfile::paper31_rpm, 128 << 24)), Msg::select_ref, 19,
               proto::ErrorCode::out_of_range);
  EXPECT_FALSE(app::app().constant_ref) << "no refused select_ref changed the configuration";
  // wrong version: CRC-valid, answered with bad_version (detail: our version)
  Bytes raw{2, static_cast<std::uint8_t>(Msg::start), 20, 0};
  const std::uint16_t c = proto::crc16_ccitt_false(raw.data(), raw.size());
  raw.push_back(static_cast<std::uint8_t>(c & 0xFF));
  raw.push_back(static_cast<std::uint8_t>(c >> 8));
  Bytes enc(raw.size() + 2);
  enc.resize(proto::cobs_encode(raw.data(), raw.size(), enc.data(), enc.size()));
  Bytes wire{0};
  wire.insert(wire.end(), enc.begin(), enc.end());
  wire.push_back(0);
  push(wire);
  app::background();
  Rx r = take();
  ASSERT_EQ(r.frames.size(), 1U);
  expect_error(r.frames[0], Msg::start, 20, proto::ErrorCode::bad_version);
  EXPECT_EQ(r.frames[0].payload[2], proto::kVersion);
  EXPECT_FALSE(app::app().drive.shared.req_start.load()) << "a wrong-version start is not acted on";
  // wrong CRC: dropped silently, counted
  Bytes bad = frame(Msg::start, 21);
  bad[bad.size() - 2] ^= 0x01;  // last COBS data byte (part of the CRC)
  push(bad);
  app::background();
  r = take();
  EXPECT_TRUE(r.frames.empty());
  EXPECT_TRUE(r.lines.empty());
  EXPECT_FALSE(app::app().drive.shared.req_start.load());
  isr(3);
  EXPECT_EQ(state(), DriveState::idle);
  // truncated start: the frame minus its closing delimiter, then the closing delimiter of a
  // sender that gave up: CRC/length checks fail, nothing happens
  Bytes cut = frame(Msg::start, 22);
  cut.resize(cut.size() - 3);
  cut.push_back(0);
  push(cut);
  app::background();
  EXPECT_TRUE(take().frames.empty());
  EXPECT_FALSE(app::app().drive.shared.req_start.load());
  EXPECT_EQ(counter(kVer), 1U);
  EXPECT_EQ(counter(kCrc) + counter(kTrunc) + counter(kCobs), 2U);
  EXPECT_EQ(counter(kUnknown), 2U);
  EXPECT_EQ(counter(kLen), 2U);
  EXPECT_EQ(counter(kRange), 6U);
  // init() resets the counters with the drive
  SetUp();
  EXPECT_EQ(counter(kRange), 0U);
}

TEST_F(Frames, CountersCountEveryReason) {
  request(static_cast<Msg>(0x42), 1);
  request(Msg::set_speed, 2, {1});
  request(Msg::set_telemetry, 3, u16(1));
  push({0x00, 0x05, 0x01, 0x00});  // malformed COBS
  Bytes huge{0x00};
  huge.insert(huge.end(), 200, 0x01);  // non-text (a text-like run would be given back as text);
  // dropped at the length bound, the rest of it is a binary line (with the next one: no newline)
  push(huge);  // oversized
  app::background();
  fake_hal::s().rx.push_back('r');
  fake_hal::s().rx.push_back(0x01);  // a non-text byte: the line is dropped, not executed
  fake_hal::send("un");
  app::background();
  const Rx dropped = take();
  ASSERT_EQ(dropped.lines.size(), 1U) << "a line with a binary byte is answered, never executed";
  EXPECT_EQ(dropped.lines[0], "err line dropped: it holds a byte that is not console text");
  EXPECT_EQ(counter(kUnknown), 1U);
  EXPECT_EQ(counter(kLen), 1U);
  EXPECT_EQ(counter(kRange), 1U);
  EXPECT_EQ(counter(kCobs), 1U);
  EXPECT_EQ(counter(kOver), 1U);
  EXPECT_EQ(counter(kBinary), 1U);
  EXPECT_EQ(counter(kOk), 3U + 7U) << "the three requests, six counters requests before this one, and this one";
  to_run();
  expect_error(request(Msg::select_ref, 40, ref(proto::RefProfile::zero, 0)), Msg::select_ref, 40, proto::ErrorCode::bad_state);
  EXPECT_EQ(counter(kState), 1U);
}

TEST_F(Frames, AsciiAndFramesInterleavedInOneBurst) {
  Bytes s;
  auto text = [&](const std::string& t) { s.insert(s.end(), t.begin(), t.end()); };
  text("ref constant rad_s 10\n");
  const Bytes f1 = frame(Msg::get_params, 1);
  s.insert(s.end(), f1.begin(), f1.end());
  text("status\n");
  const Bytes f2 = frame(Msg::get_info, 2);
  s.insert(s.end(), f2.begin(), f2.end());
  text("sta");  // a partial line, then a frame: the partial line is discarded
  const Bytes f3 = frame(Msg::get_status, 3);
  s.insert(s.end(), f3.begin(), f3.end());
  text("id\n");
  push(s);
  app::background();
  app::isr_adc_eoc();  // the status reply goes out with the next ISR snapshot
  app::background();
  const Rx r = take();
  ASSERT_EQ(r.lines.size(), 3U);
  EXPECT_EQ(r.lines[0], "ok ref constant 10000 mrad/s");
  EXPECT_EQ(r.lines[1], "ok status idle fault none");
  EXPECT_EQ(r.lines[2].rfind("ok id hinf-fw", 0), 0U);
  ASSERT_EQ(r.frames.size(), 3U);
  expect_ok(r.frames[0], Msg::get_params, 1);
  ASSERT_EQ(r.frames[0].len, proto::kParamsLen);
  EXPECT_EQ(proto::get_u32(r.frames[0].payload), 20000U) << "f_pwm_Hz";
  EXPECT_EQ(r.frames[0].payload[7], 1U) << "constant reference selected by the ASCII line before";
  EXPECT_EQ(proto::get_i32(r.frames[0].payload + 8), 10000) << "its target in mrad/s";
  expect_ok(r.frames[1], Msg::get_info, 2);
  EXPECT_EQ(r.frames[1].payload[0], proto::kVersion);
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(r.frames[1].payload + 8), 7), "hinf-fw");
  expect_ok(r.frames[2], Msg::get_status, 3);
}

TEST_F(Frames, TelemetryAtTheConfiguredRateAndOff) {
  expect_ok(request(Msg::set_telemetry, 1, u16(100)), Msg::set_telemetry, 1);
  for (int k = 0; k < 1000; ++k) {
    isr();
    app::background();
  }
  Rx r = take();
  ASSERT_EQ(r.frames.size(), 10U);
  for (std::size_t k = 0; k < r.frames.size(); ++k) {
    const proto::Frame& f = r.frames[k];
    ASSERT_EQ(f.type, static_cast<std::uint8_t>(Msg::telemetry));
    ASSERT_EQ(f.len, proto::kTelemetryLen);
    EXPECT_EQ(f.seq, k);
    if (k > 0) {
      EXPECT_EQ(proto::get_u32(f.payload) - proto::get_u32(r.frames[k - 1].payload), 100U) << "one per 100 periods";
    }
    EXPECT_EQ(f.payload[36], static_cast<std::uint8_t>(DriveState::idle));
    // the fake HAL's bus counts in volts (board file scale); 1 mV: the rounding to mV
    EXPECT_NEAR(proto::get_i32(f.payload + 32) * 1e-3, fake_hal::s().adc.v_bus_counts * hinf::board::bus_V_per_count, 1e-3);
    EXPECT_EQ(proto::get_i32(f.payload + 38), proto::kAngleErrUnknown);
    EXPECT_EQ(proto::get_i32(f.payload + 42), proto::kEstimateUnknown) << "R_hat: the default design has none";
    EXPECT_EQ(proto::get_i32(f.payload + 46), proto::kEstimateUnknown) << "L_hat";
  }
  // the main loop does not run: the ISR counts overruns instead of overwriting the snapshot
  isr(500);
  expect_ok(request(Msg::set_telemetry, 2, u16(0)), Msg::set_telemetry, 2);
  EXPECT_GE(counter(kOverrun), 3U);
  take();
  for (int k = 0; k < 5000; ++k) {
    isr();
    app::background();
  }
  EXPECT_TRUE(take().frames.empty()) << "telemetry off";
}

// start at 30 rad/s with telemetry every 20 periods, run 10000 periods: what was sent
Rx run_with_telemetry() {
  expect_ok(request(Msg::set_speed, 1, i32(30000)), Msg::set_speed, 1);
  expect_ok(request(Msg::start, 2), Msg::start, 2);
  expect_ok(request(Msg::set_telemetry, 3, u16(20)), Msg::set_telemetry, 3);
  for (int k = 0; k < 10000; ++k) {
    isr();
    app::background();
  }
  return take();
}

TEST_F(Frames, TelemetryShowsTheRunningDrive) {
  const Rx r = run_with_telemetry();
  ASSERT_GE(r.frames.size(), 400U);
  const proto::Frame& last = r.frames.back();
  EXPECT_EQ(last.payload[36], static_cast<std::uint8_t>(DriveState::run));
  EXPECT_EQ(proto::get_i32(last.payload + 24), 30000) << "reference reached 30 rad/s";
  // encoder standing still in the fake HAL: the telemetry speed estimate is 0
  EXPECT_EQ(proto::get_i32(last.payload + 20), 0);
}

// robust_adapt's running estimates in the frame: R_hat in mohm and L_hat in nH, from the start of
// RUN (its identification starts from the motor file's values and the fake HAL's currents do not
// move them far in 0.5 s: the bounds are its clamps, [r_min, r_max] R and [l_min, l_max] L).
TEST_F(Frames, TelemetryCarriesTheLawsEstimates) {
  const std::string lines = "design robust_adapt\nangle estimated\n";
  push(Bytes(lines.begin(), lines.end()));
  app::background();
  take();
  // (the fake HAL's currents are no motor: the sensorless drive faults after a while; the frames
  // sent while it ran carry the estimates)
  int in_run = 0;
  for (const proto::Frame& f : run_with_telemetry().frames) {
    if (f.payload[36] != static_cast<std::uint8_t>(DriveState::run)) continue;
    // (the period that enters RUN is latched before the law's first step: no estimate yet)
    if (in_run++ == 0 && proto::get_i32(f.payload + 42) == proto::kEstimateUnknown) continue;
    const double r_ohm = proto::get_i32(f.payload + 42) * 1e-3, l_H = proto::get_i32(f.payload + 46) * 1e-9;
    EXPECT_GE(r_ohm, 0.5 * hinf::motor::R_ohm);
    EXPECT_LE(r_ohm, 2.5 * hinf::motor::R_ohm);
    EXPECT_GE(l_H, 0.33 * hinf::motor::L_H);
    EXPECT_LE(l_H, 3.0 * hinf::motor::L_H);
  }
  EXPECT_GE(in_run, 10) << "telemetry frames while the drive ran";
}

}  // namespace

// Generic parameter access: every parameter enumerable by index (name, unit, range, default,
// value), set with the console's range and state checks, saved to flash.
TEST_F(Frames, ParametersByIndexSetAndSave) {
  const proto::Frame first = request(Msg::param_info, 10, {0U});
  expect_ok(first, Msg::param_info, 10);
  ASSERT_EQ(first.len, proto::kParamInfoLen);
  const std::size_t n = first.payload[1];
  EXPECT_EQ(n, hinf::app::params::count());
  int accel = -1, current = -1;
  for (std::size_t k = 0; k < n; ++k) {
    const proto::Frame f = request(Msg::param_info, static_cast<std::uint8_t>(k), {static_cast<std::uint8_t>(k)});
    ASSERT_EQ(f.len, proto::kParamInfoLen);
    const std::string name(reinterpret_cast<const char*>(f.payload + 20));
    const std::string unit(reinterpret_cast<const char*>(f.payload + 20 + proto::kParamNameBytes));
    EXPECT_EQ(name, hinf::app::params::def(k).name);
    EXPECT_EQ(unit, hinf::app::params::def(k).unit);
    EXPECT_EQ(proto::get_i32(f.payload + 4), proto::get_i32(f.payload + 16)) << name << ": value = default after boot";
    if (name == "accel_max") accel = static_cast<int>(k);
    if (name == "current_max") current = static_cast<int>(k);
  }
  expect_error(request(Msg::param_info, 11, {static_cast<std::uint8_t>(n)}), Msg::param_info, 11, proto::ErrorCode::out_of_range);
  ASSERT_GE(accel, 0);
  ASSERT_GE(current, 0);
  auto set = [](int k, std::int32_t v) {
    Bytes p{static_cast<std::uint8_t>(k)};
    const Bytes b = i32(v);
    p.insert(p.end(), b.begin(), b.end());
    return request(Msg::param_set, 12, p);
  };
  const proto::Frame ok = set(accel, 5000);  // 500.0 rad/s^2
  expect_ok(ok, Msg::param_set, 12);
  ASSERT_EQ(ok.len, proto::kParamSetLen);
  EXPECT_EQ(proto::get_i32(ok.payload + 1), 5000);
  EXPECT_EQ(app::app().limits.a_max_Q12_radps2, 500 * 4096);
  expect_error(set(accel, 0), Msg::param_set, 12, proto::ErrorCode::out_of_range);
  expect_error(set(current, 1000), Msg::param_set, 12, proto::ErrorCode::read_only);
  const proto::Frame sv = request(Msg::param_save, 13);
  expect_ok(sv, Msg::param_save, 13);
  ASSERT_EQ(sv.len, proto::kParamSaveLen);
  EXPECT_EQ(sv.payload[0], 0U);
  EXPECT_EQ(proto::get_u32(sv.payload + 1), 1U);
  // the saved value comes back at the next boot
  app::init();
  take();
  EXPECT_EQ(app::app().limits.a_max_Q12_radps2, 500 * 4096);
  // while active: an idle-only parameter and the save are refused with the state
  to_run();
  expect_error(set(accel, 6000), Msg::param_set, 12, proto::ErrorCode::bad_state);
  expect_error(request(Msg::param_save, 14), Msg::param_save, 14, proto::ErrorCode::bad_state);
}

// A latched fault: the gates go off in the ISR, then the main loop sends the console line and a
// fault_event frame (to a client that has spoken frames); get_fault reads the same snapshot.
TEST_F(Frames, FaultEventAfterTheGatesAreOffAndTheSnapshotOnRequest) {
  to_run();
  take();
  fake_hal::s().break_latched = true;
  const long from = static_cast<long>(fake_hal::s().events.size());
  isr();
  EXPECT_FALSE(fake_hal::s().gates);
  const long off = fake_hal::find(fake_hal::Ev::gates_disable, from);
  ASSERT_GE(off, 0);
  app::background();
  const long wrote = fake_hal::find(fake_hal::Ev::stream_write, from);
  EXPECT_GT(wrote, off) << "gates off first, the report second";
  const Rx r = take();
  ASSERT_EQ(r.lines.size(), 1U);
  EXPECT_EQ(r.lines[0].rfind("fault break input (hardware trip); code=5", 0), 0U) << r.lines[0];
  ASSERT_EQ(r.frames.size(), 1U);
  const proto::Frame& ev = r.frames[0];
  EXPECT_EQ(ev.type, static_cast<std::uint8_t>(Msg::fault_event));
  ASSERT_EQ(ev.len, proto::kFaultLen);
  EXPECT_EQ(ev.payload[0], 5U);  // latched now: break_input
  EXPECT_EQ(ev.payload[1], 5U);  // the snapshot's code
  EXPECT_EQ(ev.payload[2], static_cast<std::uint8_t>(DriveState::run));
  // the fake ADC's bus counts in mV (1 mV: the rounding of the pu -> mV coefficient)
  EXPECT_NEAR(proto::get_i32(ev.payload + 24), fake_hal::s().adc.v_bus_counts * hinf::board::bus_V_per_count * 1e3, 1.0);
  const proto::Frame g = request(Msg::get_fault, 20);
  expect_ok(g, Msg::get_fault, 20);
  ASSERT_EQ(g.len, proto::kFaultLen);
  EXPECT_EQ(Bytes(g.payload, g.payload + g.len), Bytes(ev.payload, ev.payload + ev.len));
  // no second event for the same fault
  app::background();
  EXPECT_TRUE(take().frames.empty());
}

// A console-only client (no frame received since boot) never gets a binary fault frame.
TEST(FramesConsoleOnly, NoFaultFrameWithoutAFramedClient) {
  fake_hal::reset();
  app::init();
  take();
  fake_hal::s().break_latched = true;
  isr();
  app::background();
  const Rx r = take();
  EXPECT_EQ(r.lines.size(), 1U);
  EXPECT_TRUE(r.frames.empty());
  EXPECT_EQ(fake_hal::s().tx.find('\0'), std::string::npos);
}
namespace {
TEST_F(Frames, IdentifyStartsFromIdleOnlyAndReportsItsProgress) {
  expect_error(request(Msg::identify, 1, {0}), Msg::identify, 1, proto::ErrorCode::out_of_range);
  expect_error(request(Msg::identify, 2, {51}), Msg::identify, 2, proto::ErrorCode::out_of_range);
  expect_error(request(Msg::identify, 3), Msg::identify, 3, proto::ErrorCode::bad_length);
  proto::Frame g = request(Msg::get_identify, 4);
  expect_ok(g, Msg::get_identify, 4);
  ASSERT_EQ(g.len, proto::kIdentifyReplyLen);
  EXPECT_EQ(g.payload[0], 0U) << "not running";
  EXPECT_EQ(g.payload[3], 0U) << "no result yet";
  expect_ok(request(Msg::identify, 5, {7}), Msg::identify, 5);
  // offset calibration, then the ident state with the gates on and the first step posted
  isr(2 + (1 << hinf::drive::kOffsetLog2Periods));
  app::background();
  take();  // the progress line
  EXPECT_EQ(state(), DriveState::ident);
  EXPECT_TRUE(fake_hal::s().gates);
  g = request(Msg::get_identify, 6);
  ASSERT_EQ(g.len, proto::kIdentifyReplyLen);
  EXPECT_EQ(g.payload[0], 1U) << "running";
  EXPECT_GE(g.payload[1], 1U) << "a step in progress";
  EXPECT_EQ(g.payload[3], 0U);
  // a second identify and a start are refused while it runs, with the state as detail
  const proto::Frame e = request(Msg::identify, 7, {7});
  expect_error(e, Msg::identify, 7, proto::ErrorCode::bad_state);
  EXPECT_EQ(e.payload[2], static_cast<std::uint8_t>(DriveState::ident));
  expect_error(request(Msg::start, 8), Msg::start, 8, proto::ErrorCode::bad_state);
}
}  // namespace
