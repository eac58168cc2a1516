// The framed command/telemetry front end (frames.h; protocol: firmware/proto/README.md).
// MAIN LOOP except telemetry_isr (CALLED IN INTERRUPT CONTEXT).
#include "app/frames.h"

#include <cstddef>
#include <cstdint>

#include "app/app_state.h"
#include "app/executor.h"
#include "control/feedforward.h"
#include "drive/setpoint.h"
#include "hal/hal.h"
#include "motor/motor_config.h"
#include "proto/messages.h"
#include "units/per_unit.h"

namespace hinf::app {
namespace {

namespace hal = hinf::hal;
using proto::ErrorCode;
using proto::Msg;

// Unit conversions of the telemetry (main loop): x * c rounded to nearest, saturated to int32
// (ctl::apply). pu -> uA, pu -> mV, Q16 rad/s -> mrad/s.
constexpr ctl::CoefBuild kPuToMicroamp = ctl::make_coef(pu::kIBase_A * 1e6 / 2147483648.0);
constexpr ctl::CoefBuild kPuToMillivolt = ctl::make_coef(pu::kVBase_V * 1e3 / 2147483648.0);
constexpr ctl::CoefBuild kQ16ToMilli = ctl::make_coef(1000.0 / 65536.0);
static_assert(kPuToMicroamp.ok && kPuToMillivolt.ok && kQ16ToMilli.ok, "telemetry unit coefficients fit");

// mrad/s -> Q15.16 rad/s: round(v * 65536 / 1000), exact in int64 for |v| <= kMaxSpeed_mrad_s
// (< 2^25, product < 2^41); the result |w| < 2^31 by the range check. Rounds half away from 0.
std::int32_t mrad_to_Q16(std::int32_t v) {
  const std::int64_t p = std::int64_t{v} * 65536;
  return static_cast<std::int32_t>(p >= 0 ? (p + 500) / 1000 : -((-p + 500) / 1000));
}
static_assert(std::int64_t{proto::kMaxSpeed_mrad_s} * 65536 / 1000 < 2147483647LL, "speed range fits Q15.16");
std::int32_t Q16_to_mrad(std::int32_t w) { return ctl::apply(w, kQ16ToMilli.c); }

// Motor constants in integer units for the params reply (compile time, rounded).
constexpr std::uint32_t micro(double v) { return static_cast<std::uint32_t>(v * 1e6 + 0.5); }
constexpr std::uint32_t nano(double v) { return static_cast<std::uint32_t>(v * 1e9 + 0.5); }

FramesState& fs() { return app().frames; }

void send(Msg type, std::uint8_t seq, const std::uint8_t* payload, std::size_t len) {
  std::uint8_t wire[proto::kMaxWireBytes];
  const std::size_t n = proto::encode_frame(static_cast<std::uint8_t>(type), seq, payload, len, wire, sizeof wire);
  if (n == 0U) return;  // cannot happen: every payload here is <= kMaxPayload (static_asserts below)
  if (hal::stream_write(wire, n) != n) proto::count_sat(fs().counters.tx_short);
}

void reply_error(std::uint8_t req_type, std::uint8_t seq, ErrorCode code, std::uint8_t detail = 0U) {
  const std::uint8_t p[proto::kErrorLen] = {req_type, static_cast<std::uint8_t>(code), detail};
  send(Msg::error, seq, p, sizeof p);
}

void reply_empty(std::uint8_t req_type, std::uint8_t seq) {
  send(static_cast<Msg>(req_type | proto::kResponseBit), seq, nullptr, 0U);
}

// Executor status -> reply (ok: empty response).
void reply_exec(const proto::Frame& f, ExecStatus st) {
  FrameCounters& c = fs().counters;
  switch (st) {
    case ExecStatus::ok: return reply_empty(f.type, f.seq);
    case ExecStatus::bad_state:
      proto::count_sat(c.bad_state);
      return reply_error(f.type, f.seq, ErrorCode::bad_state, static_cast<std::uint8_t>(published_state(app())));
    case ExecStatus::plan_failed:
      proto::count_sat(c.plan_failed);
      return reply_error(f.type, f.seq, ErrorCode::plan_failed);
  }
}

void out_of_range(const proto::Frame& f) {
  proto::count_sat(fs().counters.out_of_range);
  reply_error(f.type, f.seq, ErrorCode::out_of_range);
}

bool speed_in_range(std::int32_t v) { return v <= proto::kMaxSpeed_mrad_s && v >= -proto::kMaxSpeed_mrad_s; }

void send_info(std::uint8_t seq) {
  std::uint8_t p[proto::kInfoLen] = {};
  p[0] = proto::kVersion;
  p[1] = static_cast<std::uint8_t>(motor::pole_pairs);
  proto::put_u16(p + 2, proto::kMinTelemetryDecimation);
  proto::put_u32(p + 4, pu::kPwmPeriodsPerSecond);
  const char name[] = "hinf-fw";
  for (std::size_t k = 0U; k + 1U < sizeof name; ++k) p[8U + k] = static_cast<std::uint8_t>(name[k]);
  send(static_cast<Msg>(static_cast<std::uint8_t>(Msg::get_info) | proto::kResponseBit), seq, p, sizeof p);
}

std::int32_t current_ref_mrad_s(const App& a) {
  if (published_state(a) != DriveState::run) return 0;
  ctl::RefCursor c;
  const drive::Shared& sh = a.drive.shared;
  return Q16_to_mrad(drive::slot_sample(a.drive.cfg, sh.ref_active.load(std::memory_order_acquire),
                                        sh.n_published.load(std::memory_order_acquire), c)
                         .omega_Q16_radps);
}

void send_status(std::uint8_t seq) {
  const App& a = app();
  const drive::Shared& sh = a.drive.shared;
  const FramesState& s = fs();
  std::uint8_t p[proto::kStatusLen] = {};
  p[0] = static_cast<std::uint8_t>(published_state(a));
  p[1] = sh.fault.load(std::memory_order_acquire);
  p[2] = static_cast<std::uint8_t>(a.drive.cfg.design);
  p[3] = sh.ref_active.load(std::memory_order_acquire);
  proto::put_u32(p + 4, sh.n_published.load(std::memory_order_acquire));
  proto::put_i32(p + 8, current_ref_mrad_s(a));
  proto::put_i32(p + 12, Q16_to_mrad(s.latest.w_hat_Q16));
  proto::put_u16(p + 16, s.decimation.load(std::memory_order_relaxed));
  p[18] = a.speed_cmd_pending ? 1U : 0U;
  p[19] = a.constant_ref ? 1U : 0U;
  proto::put_u32(p + 20, s.telemetry_sent);
  proto::put_i32(p + 24, Q16_to_mrad(a.constant_target_Q16));
  send(static_cast<Msg>(static_cast<std::uint8_t>(Msg::get_status) | proto::kResponseBit), seq, p, sizeof p);
}

// The reply goes out with the next snapshot (frames_background), normally one period later; if
// kMaxPendingStatus replies already wait, this one is answered at once from the latest snapshot.
void queue_status(std::uint8_t seq) {
  FramesState& s = fs();
  if (s.status_pending >= kMaxPendingStatus) return send_status(seq);
  s.status_seq[s.status_pending++] = seq;
  s.snap_request.store(true, std::memory_order_release);
  s.armed.store(static_cast<std::uint8_t>(s.armed.load(std::memory_order_relaxed) | 2U), std::memory_order_release);
}

void send_params(std::uint8_t seq) {
  const App& a = app();
  const drive::Config& cfg = a.drive.cfg;
  std::uint8_t p[proto::kParamsLen] = {};
  proto::put_u32(p + 0, pu::kPwmPeriodsPerSecond);
  p[4] = static_cast<std::uint8_t>(motor::pole_pairs);
  p[5] = static_cast<std::uint8_t>(cfg.design);
  p[6] = a.ref_start_slot;
  p[7] = a.constant_ref ? 1U : 0U;
  proto::put_i32(p + 8, Q16_to_mrad(a.constant_target_Q16));
  proto::put_i32(p + 12, cfg.scale_Q24[drive::kSlotPaperRpm]);
  proto::put_i32(p + 16, cfg.scale_Q24[drive::kSlotPaperRad]);
  proto::put_i32(p + 20, a.limits.a_max_Q12_radps2);
  proto::put_i32(p + 24, a.limits.j_max_Q8_radps3);
  proto::put_u32(p + 28, micro(motor::R_ohm));
  proto::put_u32(p + 32, nano(motor::L_H));
  proto::put_u32(p + 36, micro(motor::phi_Wb));
  proto::put_u16(p + 40, fs().decimation.load(std::memory_order_relaxed));
  proto::put_u16(p + 42, proto::kMinTelemetryDecimation);
  send(static_cast<Msg>(static_cast<std::uint8_t>(Msg::get_params) | proto::kResponseBit), seq, p, sizeof p);
}

void send_counters(std::uint8_t seq) {
  const FramesState& s = fs();
  const proto::RxCounters& rx = s.decoder.counters();
  const FrameCounters& c = s.counters;
  const std::uint32_t v[proto::kCountersLen / 4U] = {
      rx.frames_ok,
      rx.rejected[static_cast<std::size_t>(proto::Reject::cobs)],
      rx.rejected[static_cast<std::size_t>(proto::Reject::truncated)],
      rx.rejected[static_cast<std::size_t>(proto::Reject::oversized)],
      rx.rejected[static_cast<std::size_t>(proto::Reject::crc)],
      rx.rejected[static_cast<std::size_t>(proto::Reject::version)],
      c.unknown_type, c.bad_length, c.out_of_range, c.bad_state, c.plan_failed, c.binary_lines, c.tx_short,
      s.overruns.load(std::memory_order_relaxed),
  };
  std::uint8_t p[proto::kCountersLen] = {};
  for (std::size_t k = 0U; k < sizeof v / sizeof v[0]; ++k) proto::put_u32(p + 4U * k, v[k]);
  send(static_cast<Msg>(static_cast<std::uint8_t>(Msg::get_counters) | proto::kResponseBit), seq, p, sizeof p);
}

// A frame that passed the framing checks: type, length, range, state; then the executor.
void handle(const proto::Frame& f) {
  App& a = app();
  FrameCounters& c = fs().counters;
  const int want = proto::request_length(f.type);
  if (want < 0) {
    proto::count_sat(c.unknown_type);
    return reply_error(f.type, f.seq, ErrorCode::unknown_type);
  }
  if (f.len != static_cast<std::size_t>(want)) {
    proto::count_sat(c.bad_length);
    return reply_error(f.type, f.seq, ErrorCode::bad_length);
  }
  switch (static_cast<Msg>(f.type)) {
    case Msg::get_info: return send_info(f.seq);
    case Msg::start: return reply_exec(f, exec_start(a));
    case Msg::stop: exec_stop(a); return reply_empty(f.type, f.seq);
    case Msg::clear_faults:
      if (exec_clear(a) != nullptr) {  // the cause is still present (protect.cpp)
        proto::count_sat(c.bad_state);
        return reply_error(f.type, f.seq, ErrorCode::bad_state, static_cast<std::uint8_t>(published_state(a)));
      }
      return reply_empty(f.type, f.seq);
    case Msg::set_speed: {
      const std::int32_t v = proto::get_i32(f.payload);
      if (!speed_in_range(v)) return out_of_range(f);
      return reply_exec(f, exec_speed(a, mrad_to_Q16(v)));
    }
    case Msg::select_ref: {
      const std::uint8_t profile = f.payload[0];
      const std::int32_t arg = proto::get_i32(f.payload + 1);
      switch (static_cast<proto::RefProfile>(profile)) {
        case proto::RefProfile::zero:
          if (arg != 0) return out_of_range(f);
          return reply_exec(f, exec_ref_zero(a));
        case proto::RefProfile::paper31_rpm:
        case proto::RefProfile::paper31_rad_s:
          if (arg > (127 << 24) || arg < -(127 << 24)) return out_of_range(f);  // as the console: |scale| <= 127
          return reply_exec(f, exec_ref_paper31(a, profile == static_cast<std::uint8_t>(proto::RefProfile::paper31_rpm), arg));
        case proto::RefProfile::constant:
          if (!speed_in_range(arg)) return out_of_range(f);
          return reply_exec(f, exec_ref_constant(a, mrad_to_Q16(arg)));
      }
      return out_of_range(f);  // unknown profile
    }
    case Msg::get_status: return queue_status(f.seq);
    case Msg::get_params: return send_params(f.seq);
    case Msg::set_telemetry: {
      const std::uint16_t dec = proto::get_u16(f.payload);
      if (dec != 0U && dec < proto::kMinTelemetryDecimation) return out_of_range(f);
      FramesState& s = fs();
      s.decimation.store(dec, std::memory_order_relaxed);
      const auto armed = static_cast<std::uint8_t>((s.armed.load(std::memory_order_relaxed) & 2U) | (dec != 0U ? 1U : 0U));
      s.armed.store(armed, std::memory_order_release);
      return reply_empty(f.type, f.seq);
    }
    case Msg::get_counters: return send_counters(f.seq);
    case Msg::telemetry:
    case Msg::error: break;  // not requests: request_length() < 0 above
  }
}

static_assert(proto::kInfoLen <= proto::kMaxPayload && proto::kStatusLen <= proto::kMaxPayload &&
                  proto::kParamsLen <= proto::kMaxPayload && proto::kCountersLen <= proto::kMaxPayload &&
                  proto::kTelemetryLen <= proto::kMaxPayload,
              "every reply fits one frame");

}  // namespace

StreamByte frames_feed(std::uint8_t byte) {
  FramesState& s = fs();
  switch (s.decoder.feed(byte)) {
    case proto::FrameDecoder::Event::text: return StreamByte::text;
    case proto::FrameDecoder::Event::frame_start: return StreamByte::line_discarded;
    case proto::FrameDecoder::Event::consumed: return StreamByte::frame;
    case proto::FrameDecoder::Event::frame: handle(s.decoder.frame()); return StreamByte::frame;
    case proto::FrameDecoder::Event::rejected:
      if (s.decoder.last_reject() == proto::Reject::version) {
        // CRC-valid header with another version: answer in ours, quoting type and seq
        reply_error(s.decoder.frame().type, s.decoder.frame().seq, ErrorCode::bad_version, proto::kVersion);
      }
      return StreamByte::frame;
  }
  return StreamByte::frame;
}

void frames_count_binary_line() { proto::count_sat(fs().counters.binary_lines); }

void frames_background() {
  FramesState& s = fs();
  if (!s.snap_ready.load(std::memory_order_acquire)) return;
  s.latest = s.snap;
  s.snap_ready.store(false, std::memory_order_release);
  for (std::uint8_t k = 0U; k < s.status_pending && k < kMaxPendingStatus; ++k) send_status(s.status_seq[k]);
  s.status_pending = 0U;
  if (!s.latest.for_telemetry || s.decimation.load(std::memory_order_relaxed) == 0U) return;
  const TelemetrySnapshot& t = s.latest;
  std::uint8_t p[proto::kTelemetryLen] = {};
  proto::put_u32(p + 0, t.period);
  proto::put_i32(p + 4, ctl::apply(t.i_d_pu, kPuToMicroamp.c));
  proto::put_i32(p + 8, ctl::apply(t.i_q_pu, kPuToMicroamp.c));
  proto::put_i32(p + 12, ctl::apply(t.v_d_pu, kPuToMillivolt.c));
  proto::put_i32(p + 16, ctl::apply(t.v_q_pu, kPuToMillivolt.c));
  proto::put_i32(p + 20, Q16_to_mrad(t.w_hat_Q16));
  proto::put_i32(p + 24, Q16_to_mrad(t.w_ref_Q16));
  proto::put_u32(p + 28, t.theta_q32);
  // counts -> pu is the shift of the ISR (exact, < 2^31), then pu -> mV
  proto::put_i32(p + 32, ctl::apply(static_cast<std::int32_t>(std::uint32_t{t.v_bus_counts} << pu::kAdcToQ31Shift), kPuToMillivolt.c));
  p[36] = t.state;
  p[37] = t.fault;
  proto::put_i32(p + 38, proto::kAngleErrUnknown);
  send(Msg::telemetry, s.telemetry_seq++, p, sizeof p);
  proto::count_sat(s.telemetry_sent);
}

}  // namespace hinf::app
