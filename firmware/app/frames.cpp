// The framed command/telemetry front end (frames.h; protocol: firmware/proto/README.md).
// MAIN LOOP except telemetry_isr (CALLED IN INTERRUPT CONTEXT).
#include "app/frames.h"

#include <cstddef>
#include <cstdint>

#include "app/app_state.h"
#include "app/executor.h"
#include "app/params.h"
#include "app/identify.h"
#include "app/protect.h"
#include "app/text_line.h"
#include "app/unit_coefs.h"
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

// Unit conversions of the telemetry (main loop, app/unit_coefs.h): x * c rounded to nearest,
// saturated to int32 (ctl::apply).

// mrad/s -> Q15.16 rad/s: round(v * 65536 / 1000), exact in int64 for |v| <= kMaxSpeed_mrad_s
// (< 2^25, product < 2^41); the result |w| < 2^31 by the range check. Rounds half away from 0.
std::int32_t mrad_to_Q16(std::int32_t v) {
  const std::int64_t p = std::int64_t{v} * 65536;
  return static_cast<std::int32_t>(p >= 0 ? (p + 500) / 1000 : -((-p + 500) / 1000));
}
static_assert(std::int64_t{proto::kMaxSpeed_mrad_s} * 65536 / 1000 < 2147483647LL, "speed range fits Q15.16");
std::int32_t Q16_to_mrad(std::int32_t w) { return ctl::apply(w, kQ16ToMilli); }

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
    case ExecStatus::over_limit:  // above the parameter speed_max
      proto::count_sat(c.out_of_range);
      return reply_error(f.type, f.seq, ErrorCode::out_of_range);
    case ExecStatus::refused:
      proto::count_sat(c.bad_state);
      return reply_error(f.type, f.seq, ErrorCode::bad_state, static_cast<std::uint8_t>(published_state(app())));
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

std::int32_t bus_mV(std::uint16_t counts) {
  // counts -> pu is the shift of the ISR (exact, < 2^31), then pu -> mV
  return ctl::apply(static_cast<std::int32_t>(std::uint32_t{counts} << pu::kAdcToQ31Shift), kPuToMillivolt);
}

// The fault payload (get_fault reply and fault_event): the latched code now and the snapshot of
// the last fault entered (drive/record.h), in the telemetry's units.
void fault_payload(std::uint8_t* p) {
  const App& a = app();
  const drive::FaultSnapshot& s = a.drive.snap;
  p[0] = a.drive.shared.fault.load(std::memory_order_acquire);
  p[1] = s.code;
  p[2] = s.state;
  p[3] = 0U;
  proto::put_i32(p + 4, s.detail);
  proto::put_u32(p + 8, s.n);
  for (int k = 0; k < 3; ++k) proto::put_i32(p + 12 + 4 * k, ctl::apply(s.i_pu[k], kPuToMicroamp));
  proto::put_i32(p + 24, bus_mV(s.v_bus_counts));
  proto::put_i32(p + 28, Q16_to_mrad(s.omega_Q16));
}

void send_fault(std::uint8_t seq) {
  std::uint8_t p[proto::kFaultLen] = {};
  fault_payload(p);
  send(static_cast<Msg>(static_cast<std::uint8_t>(Msg::get_fault) | proto::kResponseBit), seq, p, sizeof p);
}

void put_text(std::uint8_t* p, std::size_t n, const char* t) {
  for (std::size_t k = 0U; k + 1U < n && t[k]; ++k) p[k] = static_cast<std::uint8_t>(t[k]);
}

void send_param_info(const proto::Frame& f) {
  const std::size_t k = f.payload[0];
  if (k >= params::count()) return out_of_range(f);
  const params::Def& d = params::def(k);
  std::uint8_t p[proto::kParamInfoLen] = {};
  p[0] = static_cast<std::uint8_t>(k);
  p[1] = static_cast<std::uint8_t>(params::count());
  p[2] = d.flags;
  p[3] = d.decimals;
  proto::put_i32(p + 4, params::get(app(), k));
  proto::put_i32(p + 8, d.min);
  proto::put_i32(p + 12, d.max);
  proto::put_i32(p + 16, d.def);
  put_text(p + 20, proto::kParamNameBytes, d.name);
  put_text(p + 20 + proto::kParamNameBytes, proto::kParamUnitBytes, d.unit);
  send(static_cast<Msg>(static_cast<std::uint8_t>(Msg::param_info) | proto::kResponseBit), f.seq, p, sizeof p);
}

void param_set(const proto::Frame& f) {
  App& a = app();
  const std::size_t k = f.payload[0];
  if (k >= params::count()) return out_of_range(f);
  switch (params::set(a, k, proto::get_i32(f.payload + 1))) {
    case params::SetStatus::ok: break;
    case params::SetStatus::out_of_range: return out_of_range(f);
    case params::SetStatus::read_only: return reply_error(f.type, f.seq, ErrorCode::read_only);
    case params::SetStatus::busy: return reply_exec(f, ExecStatus::bad_state);
  }
  std::uint8_t p[proto::kParamSetLen] = {};
  p[0] = static_cast<std::uint8_t>(k);
  proto::put_i32(p + 1, params::get(a, k));
  send(static_cast<Msg>(static_cast<std::uint8_t>(Msg::param_set) | proto::kResponseBit), f.seq, p, sizeof p);
}

void param_save(const proto::Frame& f) {
  const App& a = app();
  if (published_state(a) != DriveState::idle) return reply_exec(f, ExecStatus::bad_state);  // flash writes only while idle
  nv::Found w;
  const nv::Status st = params::save(a, w);
  if (st != nv::Status::ok) return reply_error(f.type, f.seq, ErrorCode::flash_failed, static_cast<std::uint8_t>(st));
  std::uint8_t p[proto::kParamSaveLen] = {};
  p[0] = w.copy;
  proto::put_u32(p + 1, w.seq);
  proto::put_u32(p + 5, w.length);
  send(static_cast<Msg>(static_cast<std::uint8_t>(Msg::param_save) | proto::kResponseBit), f.seq, p, sizeof p);
}

// identify reply: 0 u8 running, 1 u8 step, 2 u8 steps, 3 u8 result valid, 4 u8 salient, 5 u8 pole
// pairs, 6 u16 0, 8 i32 x 13 (identify_result_units), 60 i32 0.
void send_identify(std::uint8_t seq) {
  std::uint8_t p[proto::kIdentifyReplyLen] = {};
  const IdentResult& r = identify_result();
  p[0] = identify_running() ? 1U : 0U;
  p[1] = static_cast<std::uint8_t>(identify_step());
  p[2] = static_cast<std::uint8_t>(identify_steps());
  p[3] = r.valid ? 1U : 0U;
  p[4] = r.salient ? 1U : 0U;
  p[5] = static_cast<std::uint8_t>(r.pole_pairs);
  std::int32_t v[13];
  identify_result_units(v);
  for (std::size_t k = 0U; k < 13U; ++k) proto::put_i32(p + 8U + 4U * k, r.valid ? v[k] : 0);
  send(static_cast<Msg>(static_cast<std::uint8_t>(Msg::get_identify) | proto::kResponseBit), seq, p, sizeof p);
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
  protect_note_command();  // every valid request refreshes the keep-alive (app/protect.h)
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
      frames_set_decimation(dec);
      return reply_empty(f.type, f.seq);
    }
    case Msg::get_counters: return send_counters(f.seq);
    case Msg::keepalive: {
      const std::uint16_t ms = proto::get_u16(f.payload);
      if (ms > proto::kMaxKeepalive_ms) return out_of_range(f);
      protect_set_keepalive(ms);
      return reply_empty(f.type, f.seq);
    }
    case Msg::emergency_stop:
      exec_stop(a);
      a.speed_cmd_pending = false;  // nothing queued survives an emergency stop
      return reply_empty(f.type, f.seq);
    case Msg::identify: {
      const IdentStart st = identify_start(a, f.payload[0]);
      if (st == IdentStart::bad_pole_pairs) return out_of_range(f);
      if (st == IdentStart::bad_state) {
        proto::count_sat(c.bad_state);
        return reply_error(f.type, f.seq, ErrorCode::bad_state, static_cast<std::uint8_t>(published_state(a)));
      }
      return reply_empty(f.type, f.seq);
    }
    case Msg::get_identify: return send_identify(f.seq);
    case Msg::get_fault: return send_fault(f.seq);
    case Msg::param_info: return send_param_info(f);
    case Msg::param_set: return param_set(f);
    case Msg::param_save: return param_save(f);
    case Msg::fault_event:
    case Msg::telemetry:
    case Msg::error: break;  // not requests: request_length() < 0 above
  }
}

static_assert(proto::kMaxKeepalive_ms == kKeepaliveMax_ms, "framed and console keep-alive ranges agree");
static_assert(proto::kInfoLen <= proto::kMaxPayload && proto::kStatusLen <= proto::kMaxPayload &&
                  proto::kParamsLen <= proto::kMaxPayload && proto::kCountersLen <= proto::kMaxPayload &&
                  proto::kTelemetryLen <= proto::kMaxPayload && proto::kFaultLen <= proto::kMaxPayload &&
                  proto::kParamInfoLen <= proto::kMaxPayload && proto::kIdentifyReplyLen <= proto::kMaxPayload,
              "every reply fits one frame");

}  // namespace

StreamByte frames_feed(std::uint8_t byte, std::uint32_t now_us) {
  FramesState& s = fs();
  switch (s.decoder.feed(byte, now_us)) {
    case proto::FrameDecoder::Event::text: return StreamByte::text;
    case proto::FrameDecoder::Event::text_recovered: return StreamByte::text_recovered;
    case proto::FrameDecoder::Event::frame_start: return StreamByte::line_discarded;
    case proto::FrameDecoder::Event::consumed: return StreamByte::frame;
    case proto::FrameDecoder::Event::frame: handle(s.decoder.frame()); return StreamByte::frame;
    case proto::FrameDecoder::Event::rejected:
      if (s.decoder.last_reject() == proto::Reject::version) {
        // CRC-valid header with another version: answer in ours, quoting type and seq
        reply_error(s.decoder.frame().type, s.decoder.frame().seq, ErrorCode::bad_version, proto::kVersion);
      }
      if (byte != 0U) return StreamByte::binary_tail;  // dropped at the length bound (else: at its 0x00)
      return StreamByte::frame;
  }
  return StreamByte::frame;
}

void frames_fault_event() {
  FramesState& s = fs();
  if (s.decoder.counters().frames_ok == 0U) return;  // no framed client has spoken: a console-only stream stays text
  std::uint8_t p[proto::kFaultLen] = {};
  fault_payload(p);
  send(Msg::fault_event, s.fault_events++, p, sizeof p);
}

void frames_set_decimation(std::uint16_t dec) {
  FramesState& s = fs();
  s.decimation.store(dec, std::memory_order_relaxed);
  const auto armed = static_cast<std::uint8_t>((s.armed.load(std::memory_order_relaxed) & 2U) | (dec != 0U ? 1U : 0U));
  s.armed.store(armed, std::memory_order_release);
}

StreamByte frames_expire(std::uint32_t now_us) {
  switch (fs().decoder.expire(now_us)) {
    case proto::FrameDecoder::Event::text_recovered: return StreamByte::text_recovered;
    case proto::FrameDecoder::Event::rejected:
      TextLine::say("err frame dropped: incomplete, no byte for 10 ms");
      return StreamByte::line_discarded;
    default: return StreamByte::frame;
  }
}

const std::uint8_t* frames_recovered(std::size_t& n) {
  n = fs().decoder.recovered_len();
  return fs().decoder.recovered();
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
  proto::put_i32(p + 4, ctl::apply(t.i_d_pu, kPuToMicroamp));
  proto::put_i32(p + 8, ctl::apply(t.i_q_pu, kPuToMicroamp));
  proto::put_i32(p + 12, ctl::apply(t.v_d_pu, kPuToMillivolt));
  proto::put_i32(p + 16, ctl::apply(t.v_q_pu, kPuToMillivolt));
  proto::put_i32(p + 20, Q16_to_mrad(t.w_hat_Q16));
  proto::put_i32(p + 24, Q16_to_mrad(t.w_ref_Q16));
  proto::put_u32(p + 28, t.theta_q32);
  proto::put_i32(p + 32, bus_mV(t.v_bus_counts));
  p[36] = t.state;
  p[37] = t.fault;
  proto::put_i32(p + 38, proto::kAngleErrUnknown);
  // the law's R and L estimates (robust_adapt), unknown for a law without them
  const bool est = t.l_rel_q29 != 0;
  proto::put_i32(p + 42, est ? ctl::apply(t.r_hat_pu, kPuOhmToMilliohm) : proto::kEstimateUnknown);
  proto::put_i32(p + 46, est ? ctl::apply(t.l_rel_q29, kQ29ToNanohenry) : proto::kEstimateUnknown);
  send(Msg::telemetry, s.telemetry_seq++, p, sizeof p);
  proto::count_sat(s.telemetry_sent);
}

}  // namespace hinf::app
