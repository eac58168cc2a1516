// Message catalogue of the framed protocol (version kVersion = 1). Layouts (little-endian,
// offsets in bytes) are in firmware/proto/README.md; tools/hinfproto.py mirrors this file.
//
// Requests (host -> drive) have types 0x01..0x7F. The drive answers every request that passed
// the frame checks with the same seq: the response type is request | 0x80 (kResponseBit), or
// kError with an error code. Telemetry (0xC0) is sent unsolicited at the configured rate.
#pragma once

#include <cstddef>
#include <cstdint>

namespace hinf::proto {

enum class Msg : std::uint8_t {
  get_info = 0x01,        // -> info: protocol version, PWM rate, firmware name
  start = 0x10,           // as ASCII `run`
  stop = 0x11,            // as ASCII `stop`
  clear_faults = 0x12,    // as ASCII `clear`
  set_speed = 0x13,       // i32 omega_mrad_s: as ASCII `speed rad_s <omega/1000>`
  select_ref = 0x14,      // u8 profile (RefProfile), i32 arg: as ASCII `ref ...`
  get_status = 0x15,      // -> status
  get_params = 0x16,      // -> params
  set_telemetry = 0x17,   // u16 decimation (0 = off; else every N PWM periods, >= kMinTelemetryDecimation)
  get_counters = 0x18,    // -> counters (per-reason rejections)
  get_fault = 0x19,       // -> fault: the latched code and the last fault's snapshot
  param_info = 0x20,      // u8 index -> param: name, unit, range, default, value (app/params.h)
  param_set = 0x21,       // u8 index, i32 value (counts of 10^-decimals unit) -> u8 index, i32 value in force
  param_save = 0x22,      // -> u8 copy, u32 seq, u32 length: the parameters saved to flash (idle only)
  identify = 0x1A,        // u8 pole_pairs (1..50): as ASCII `identify <p>` (idle only)
  get_identify = 0x1B,    // -> identify: progress and the last result (app/identify.h)
  keepalive = 0x1C,       // u16 timeout_ms (0 = off, <= kMaxKeepalive_ms): as ASCII `keepalive <ms>`
                          // (every valid frame, this one too, refreshes the keep-alive timer)
  emergency_stop = 0x1D,  // gates off at the next PWM period (as `stop`) and a waiting speed command
                          // dropped; accepted in every state and, behind `hil`'s bridge, from any client
  telemetry = 0xC0,       // unsolicited, seq = telemetry frame counter mod 256
  fault_event = 0xC1,     // unsolicited, the fault payload, when a fault latches (to a framed client)
  error = 0xFF,           // u8 request type, u8 ErrorCode, u8 detail (drive state for bad_state)
};
inline constexpr std::uint8_t kResponseBit = 0x80U;

// Profiles of select_ref. arg: paper31_*: scale in Q8.24 (|scale| <= 127, as the ASCII `ref
// paper31 <unit> <scale>`); constant: target speed in mrad/s; zero: arg must be 0.
enum class RefProfile : std::uint8_t { zero = 0U, paper31_rpm = 1U, paper31_rad_s = 2U, constant = 3U };

enum class ErrorCode : std::uint8_t {
  bad_version = 1U,   // frame version is not kVersion
  unknown_type = 2U,  // no such request type
  bad_length = 3U,    // payload length wrong for the type
  out_of_range = 4U,  // a value outside its documented range
  bad_state = 5U,     // not allowed in the drive's state (detail: DriveState)
  plan_failed = 6U,   // the jerk-limited move cannot be planned (limits or range)
  read_only = 7U,     // param_set of a parameter fixed by the build
  flash_failed = 8U,  // param_save: the flash write failed (detail: app/record_store.h Status); the old record stands
  not_controller = 9U,  // sent by `hil`'s stream bridge: another client controls the drive
};

// Payload lengths (requests exactly, responses as sent).
inline constexpr std::size_t kSetSpeedLen = 4U, kSelectRefLen = 5U, kSetTelemetryLen = 2U, kIdentifyLen = 1U,
                             kKeepaliveLen = 2U;
inline constexpr std::uint16_t kMaxKeepalive_ms = 60000U;  // as the console's `keepalive`
inline constexpr std::size_t kIdentifyReplyLen = 8U + 14U * 4U;  // firmware/proto/README.md
inline constexpr std::size_t kErrorLen = 3U;
inline constexpr std::size_t kInfoLen = 8U + 16U;     // u8 version, u8 pole_pairs, u16 min decimation, u32 f_pwm_Hz, char[16] name
inline constexpr std::size_t kStatusLen = 28U;
inline constexpr std::size_t kParamsLen = 44U;
inline constexpr std::size_t kCountersLen = 4U * 14U;
inline constexpr std::size_t kTelemetryLen = 50U;
inline constexpr std::size_t kFaultLen = 32U;
inline constexpr std::size_t kParamInfoReqLen = 1U, kParamSetReqLen = 5U;
inline constexpr std::size_t kParamNameBytes = 20U, kParamUnitBytes = 8U;  // NUL-padded
inline constexpr std::size_t kParamInfoLen = 20U + kParamNameBytes + kParamUnitBytes;
inline constexpr std::size_t kParamSetLen = 5U, kParamSaveLen = 9U;

// Speeds in mrad/s, |omega| <= 32767 rad/s: the range of the firmware's Q15.16 rad/s (the ASCII
// console accepts the same: values that do not fit Q15.16 are refused there too).
inline constexpr std::int32_t kMaxSpeed_mrad_s = 32767000;
// Telemetry: at most one frame per kMinTelemetryDecimation PWM periods (1 kHz at 20 kHz PWM, for
// TCP and USB links; a 51-byte wire frame on the 115200-baud UART carries about 225 frames/s,
// and hinfctl warns above that).
inline constexpr std::uint16_t kMinTelemetryDecimation = 20U;
// Telemetry angle error field when the sender does not know it (the firmware never does; the
// emulator's bridge fills it in).
inline constexpr std::int32_t kAngleErrUnknown = INT32_MIN;
inline constexpr std::int32_t kEstimateUnknown = INT32_MIN;  // telemetry R_hat, L_hat: the law has none

// Request payload length, or -1 for a type that is not a request.
constexpr int request_length(std::uint8_t type) {
  switch (static_cast<Msg>(type)) {
    case Msg::get_info:
    case Msg::start:
    case Msg::stop:
    case Msg::clear_faults:
    case Msg::get_status:
    case Msg::get_params:
    case Msg::get_counters:
    case Msg::get_fault:
    case Msg::param_save: return 0;
    case Msg::param_info: return static_cast<int>(kParamInfoReqLen);
    case Msg::param_set: return static_cast<int>(kParamSetReqLen);
    case Msg::get_identify: return 0;
    case Msg::identify: return static_cast<int>(kIdentifyLen);
    case Msg::emergency_stop: return 0;
    case Msg::keepalive: return static_cast<int>(kKeepaliveLen);
    case Msg::set_speed: return static_cast<int>(kSetSpeedLen);
    case Msg::select_ref: return static_cast<int>(kSelectRefLen);
    case Msg::set_telemetry: return static_cast<int>(kSetTelemetryLen);
    case Msg::telemetry:
    case Msg::fault_event:
    case Msg::error: return -1;
  }
  return -1;
}

}  // namespace hinf::proto
