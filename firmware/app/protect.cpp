// Protections, main-loop side: detectors, boot table check, clear conditions, fault report (see
// protect.h). MAIN LOOP only.
#include "app/protect.h"

#include <cstddef>

#include "app/text_line.h"
#include "control/gain_table.h"
#include "drive/tables_check.h"
#include "hal/hal.h"

namespace hinf::app {
namespace {

namespace hal = hinf::hal;

// Main-loop state of the detectors (never touched by the ISR).
struct Detect {
  std::uint32_t seq_seen = 0U;
  struct Prev {  // what the detectors compare with the previous record
    std::uint16_t v_bus_counts = 0U;
    DriveState state{};
    fx::angle_q32 theta_q32 = 0U;
  } last;
  bool have_sample = false;
  // stall
  std::uint32_t stall_periods = 0U;
  std::int32_t stall_w_Q16 = 0;  // the drive's speed, low-passed (kStallFilterLog2)
  // phase sum (CUSUM, Q3.29 pu) and overspeed
  std::int32_t sum_cusum = 0;
  std::uint32_t overspeed_periods = 0U;
  // bus channel: reading changes seen during the offset calibration (capped), periods unchanged since
  std::uint32_t bus_moves = 0U;
  std::uint32_t bus_same = 0U;
  bool bus_live_required = false;  // parameter bus_live_check: a quiet calibration refuses the start
  // open phase window
  std::uint64_t sum[3] = {0U, 0U, 0U};  // sum of |i| >> 8 (Q1.23 pu each)
  std::uint32_t count = 0U;
  std::int64_t turn = 0;                // net frame rotation, sum of d theta (angle_q32 units, signed):
                                        // a frame that dithers about one angle does not count
  std::uint8_t win_state = 0U;
  // keep-alive
  std::uint32_t keep_ms = 0U;
  std::uint32_t keep_periods = 0U;      // 0 = off
  std::uint32_t last_cmd_seq = 0U;
  // boot check and its fault injection (inject table_bitflip)
  bool boot_done = false;
  drive::HeaderBitflip inject{};
};
Detect g_det;

void post(drive::Drive& d, FaultCode f, std::int32_t detail) {
  drive::Shared& sh = d.shared;
  if (sh.fault.load(std::memory_order_acquire) != 0U) return;
  if (sh.req_fault.load(std::memory_order_relaxed) != 0U) return;
  sh.req_detail = detail;
  sh.req_fault.store(static_cast<std::uint8_t>(f), std::memory_order_release);
}

std::uint32_t abs_u32(std::int32_t v) { return v < 0 ? 0U - static_cast<std::uint32_t>(v) : static_cast<std::uint32_t>(v); }

void reset_window(std::uint8_t st) {
  g_det.sum[0] = g_det.sum[1] = g_det.sum[2] = 0U;
  g_det.count = 0U;
  g_det.turn = 0;
  g_det.win_state = st;
}

// One new record (dn >= 1 periods since the previous one seen).
void detect(drive::Drive& d, const RecordCopy& s, const Detect::Prev& prev, bool have_prev, std::uint32_t dn) {
  const DriveState st = s.state;
  const drive::PeriodRecord::Control& c = s.rec.control;
  // ---- stall ----
  if (st == DriveState::run) {
    const std::int32_t w_ref = c.w_ref_Q16;
    const std::int64_t w_abs = w_ref < 0 ? -std::int64_t{w_ref} : std::int64_t{w_ref};
    g_det.stall_w_Q16 = fx::lowpass_q31(g_det.stall_w_Q16, c.w_hat_Q16, kStallFilterLog2);
    const std::int64_t w_along = w_ref < 0 ? -std::int64_t{g_det.stall_w_Q16} : std::int64_t{g_det.stall_w_Q16};
    const std::int64_t iq = c.i_cmd_pu, id_m = c.i_dq_pu.d, iq_m = c.i_dq_pu.q;
    // |i|^2 in Q2.62 (each square < 2^62, the sum < 2^63)
    const bool sat = iq >= kStallIqSat_pu || iq <= -std::int64_t{kStallIqSat_pu} ||
                     (d.cfg.angle == AngleSource::estimated && c.limited) ||
                     id_m * id_m + iq_m * iq_m >= std::int64_t{kStallIqSat_pu} * kStallIqSat_pu;
    if (w_abs >= kStallRefMin_Q16 && sat && 4 * w_along < w_abs) {
      g_det.stall_periods += dn;
      if (g_det.stall_periods >= kStallPeriods) post(d, FaultCode::stall, static_cast<std::int32_t>(g_det.stall_periods));
    } else {
      g_det.stall_periods = 0U;
    }
  } else {
    g_det.stall_periods = 0U;
    g_det.stall_w_Q16 = 0;
  }
  // ---- overspeed: the speed the drive runs on ----
  const std::int32_t w = st == DriveState::run ? c.w_hat_Q16 : s.omega_enc_Q16;
  if (w > drive::kOverspeed_Q16 || w < -drive::kOverspeed_Q16) {
    g_det.overspeed_periods += dn;
    if (g_det.overspeed_periods >= kOverspeedPeriods) post(d, FaultCode::overspeed, static_cast<std::int32_t>(g_det.overspeed_periods));
  } else {
    g_det.overspeed_periods = 0U;
  }
  // ---- bus channel stuck: a channel that showed its noise in the calibration, then holds one value ----
  const drive::PeriodRecord::Measured& ms = s.rec.measured;
  if (have_prev && ms.v_bus_counts != prev.v_bus_counts) {
    if (st == DriveState::offset_cal && g_det.bus_moves < kBusAliveMoves) ++g_det.bus_moves;
    g_det.bus_same = 0U;
  } else if (g_det.bus_live_required && g_det.bus_moves < kBusAliveMoves && st == DriveState::align) {
    post(d, FaultCode::bus_sensor_stuck, ms.v_bus_counts);  // quiet through the calibration: stuck from boot
  } else if (have_prev && g_det.bus_moves >= kBusAliveMoves && (st == DriveState::align || st == DriveState::run)) {
    g_det.bus_same += dn;
    if (g_det.bus_same >= kBusStuckPeriods) post(d, FaultCode::bus_sensor_stuck, ms.v_bus_counts);
  }
  // ---- phase sum ----
  if (st != DriveState::align && st != DriveState::run) {
    g_det.sum_cusum = 0;
  } else if (ms.low_sides_on) {
    const std::int32_t r = (ms.i_pu[0] >> 2) + (ms.i_pu[1] >> 2) + (ms.i_pu[2] >> 2);
    const std::int32_t cs = g_det.sum_cusum + (r < 0 ? -r : r) - kPhaseSumFloor;
    g_det.sum_cusum = cs > 0 ? cs : 0;
    if (g_det.sum_cusum > kPhaseSumLimit) post(d, FaultCode::phase_sum, r >> (pu::kAdcToQ31Shift - 2U));
  }
  // ---- open phase ----
  const auto st_code = static_cast<std::uint8_t>(st);
  if (st != DriveState::align && st != DriveState::run) {
    reset_window(st_code);
    return;
  }
  if (g_det.win_state != st_code) reset_window(st_code);
  for (int k = 0; k < 3; ++k) g_det.sum[k] += abs_u32(s.rec.measured.i_pu[k]) >> 8U;
  ++g_det.count;
  if (st == DriveState::run && have_prev && prev.state == s.state) {
    g_det.turn += fx::angle_diff(c.theta_q32, prev.theta_q32);
  }
  const bool decide = (st == DriveState::align && g_det.count >= kOpenPhaseAlignPeriods) ||
                      (st == DriveState::run && (g_det.turn >= kOpenPhaseTurn || -g_det.turn >= kOpenPhaseTurn));
  if (decide) {
    int kmax = 0, kmin = 0;
    for (int k = 1; k < 3; ++k) {
      if (g_det.sum[k] > g_det.sum[kmax]) kmax = k;
      if (g_det.sum[k] < g_det.sum[kmin]) kmin = k;
    }
    const std::uint64_t need = std::uint64_t{g_det.count} * (static_cast<std::uint32_t>(kOpenPhaseMinMean_pu) >> 8U);
    if (g_det.sum[kmax] >= need && g_det.sum[kmin] * kOpenPhaseRatio < g_det.sum[kmax]) post(d, FaultCode::open_phase, kmin);
    reset_window(st_code);
  } else if (g_det.count >= kOpenPhaseMaxPeriods) {
    reset_window(st_code);
  }
}

// ---- text output (no stdio): app/text_line.h ----
using Line = TextLine;

// Decimal digits only (0 .. 4294967295); false on anything else.
bool parse_u32(const char* t, std::uint32_t max, std::uint32_t& out) {
  if (!t || !*t) return false;
  std::uint64_t v = 0U;
  for (; *t; ++t) {
    if (*t < '0' || *t > '9') return false;
    v = v * 10U + static_cast<std::uint64_t>(*t - '0');
    if (v > max) return false;
  }
  out = static_cast<std::uint32_t>(v);
  return true;
}

bool eq(const char* a, const char* b) {
  while (*a && *a == *b) ++a, ++b;
  return *a == *b;
}

// Unit conversions for the report (main loop, integer): pu -> mA, counts -> mV, Q16 -> mrad/s.
constexpr std::int64_t kIBase_uA = static_cast<std::int64_t>(pu::kIBase_A * 1e6 + 0.5);
constexpr std::int64_t kBus_uV_per_count = static_cast<std::int64_t>(board::bus_V_per_count * 1e6 + 0.5);
std::int64_t pu_to_mA(fx::q31 i) { return (std::int64_t{i} * kIBase_uA / 1000) >> 31; }

}  // namespace

void protect_reset() { g_det = Detect{}; }

[[gnu::cold]] FaultCode protect_boot_check(std::int32_t& detail) {
  g_det.boot_done = true;
  const ctl::GainTableStatus st = drive::verify_shipped_tables(g_det.inject);
  if (st == ctl::GainTableStatus::kOk) return FaultCode::none;
  detail = static_cast<std::int32_t>(st);
  return FaultCode::table_check;
}

// A consistent copy of the ISR's latest record (sequence number Shared::n_published unchanged
// across the copy); state and encoder speed estimate in the same copy.
bool protect_read_sample(const drive::Drive& d, RecordCopy& out, std::uint32_t& seq) {
  for (int tries = 0; tries < 4; ++tries) {
    const std::uint32_t s1 = d.shared.n_published.load(std::memory_order_acquire);
    out.rec = d.record;
    out.state = static_cast<DriveState>(d.shared.state_published.load(std::memory_order_relaxed));
    out.omega_enc_Q16 = d.isr.omega_hat_Q16_radps;
    std::atomic_signal_fence(std::memory_order_acq_rel);
    const std::uint32_t s2 = d.shared.n_published.load(std::memory_order_relaxed);
    if (s1 == s2) {
      seq = s1;
      return true;
    }
  }
  return false;
}

void protect_post(drive::Drive& d, FaultCode f, std::int32_t detail) { post(d, f, detail); }

void protect_note_command() { g_det.last_cmd_seq = app().drive.shared.n_published.load(std::memory_order_acquire); }

bool protect_background(drive::Drive& d, RecordCopy& s, std::uint32_t& seq) {
  hal::watchdog_kick();
  const bool read = protect_read_sample(d, s, seq);
  if (read && seq != g_det.seq_seen) {
    if (seq < g_det.seq_seen) {  // a new `run` restarted the period counter: detectors from scratch
      g_det.stall_periods = 0U;
      g_det.sum_cusum = 0;
      g_det.overspeed_periods = 0U;
      g_det.bus_moves = 0U;
      g_det.bus_same = 0U;
      reset_window(0U);
      g_det.have_sample = false;
      g_det.seq_seen = seq - 1U;
      g_det.last_cmd_seq = seq;
    }
    const std::uint32_t dn = seq - g_det.seq_seen;
    detect(d, s, g_det.last, g_det.have_sample, dn);
    g_det.last = Detect::Prev{s.rec.measured.v_bus_counts, s.state, s.rec.control.theta_q32};
    g_det.have_sample = true;
    g_det.seq_seen = seq;
  }
  if (g_det.keep_periods != 0U) {
    const auto st = static_cast<DriveState>(d.shared.state_published.load(std::memory_order_acquire));
    if (!drive::active(st)) {
      g_det.last_cmd_seq = g_det.seq_seen;  // the timer runs only while the drive is active
    } else if (g_det.seq_seen - g_det.last_cmd_seq > g_det.keep_periods) {
      post(d, FaultCode::command_timeout, static_cast<std::int32_t>(g_det.keep_ms));
    }
  }
  return read;
}

void protect_set_keepalive(std::uint32_t ms) {
  g_det.keep_ms = ms;
  g_det.keep_periods = ms * (pu::kPwmPeriodsPerSecond / 1000U);  // 20 periods per ms at 20 kHz
  g_det.last_cmd_seq = g_det.seq_seen;
}
std::uint32_t protect_keepalive_ms() { return g_det.keep_ms; }
void protect_set_bus_live_check(bool on) { g_det.bus_live_required = on; }
bool protect_bus_live_check() { return g_det.bus_live_required; }

[[gnu::cold]] bool protect_command(char* const* tok, int nt) {
  const char* c = tok[0];
  if (eq(c, "ping")) {
    Line::say("ok ping");
    return true;
  }
  if (eq(c, "keepalive")) {
    std::uint32_t ms = 0U;
    if (nt != 2 || !parse_u32(tok[1], kKeepaliveMax_ms, ms)) {
      Line::say("err keepalive: expected a time in ms, 0 (off) .. 60000");
      return true;
    }
    protect_set_keepalive(ms);
    Line().s("ok keepalive ").i(ms).s(ms ? " ms" : " (off)").send();
    return true;
  }
  return false;
}

bool protect_inject_table_bitflip(std::uint8_t word, std::uint8_t bit) {
  if (g_det.boot_done) return false;
  g_det.inject = drive::HeaderBitflip{true, word, bit};
  return true;
}

[[gnu::cold]] const char* protect_clear_refusal(const drive::Drive& d, FaultCode f) {
  // The ISR's latest measurement (stored every period, also in fault, when the period counter
  // stands still); word-sized fields: a read across one ISR mixes two periods, harmless here.
  const drive::PeriodRecord::Measured s = d.record.measured;
  switch (f) {
    case FaultCode::bus_overvoltage:
      return s.v_bus_counts > kBusOverClear_counts ? "bus voltage still above v_bus_max - 2 V" : nullptr;
    case FaultCode::bus_undervoltage:
      return s.v_bus_counts < kBusUnderClear_counts ? "bus voltage still below v_bus_min + 2 V" : nullptr;
    case FaultCode::overcurrent:
    case FaultCode::break_input:
      for (int k = 0; k < 3; ++k) {
        if (abs_u32(s.i_pu[k]) > static_cast<std::uint32_t>(drive::kSwOvercurrent_pu / 2)) return "phase current still flowing";
      }
      return nullptr;
    case FaultCode::table_check:
      return drive::verify_shipped_tables(g_det.inject) == ctl::GainTableStatus::kOk ? nullptr : "gain table still fails its check";
    default:
      return nullptr;
  }
}

[[gnu::cold]] void protect_report_fault(const drive::Drive& d, FaultCode f) {
  const drive::FaultSnapshot& s = d.snap;
  Line l;
  l.s("fault ").s(drive::fault_text(f)).s("; code=").i(static_cast<int>(f)).s(" detail=").i(s.detail);
  if (f == FaultCode::table_check) l.s(" (").s(ctl::gain_table_status_text(static_cast<ctl::GainTableStatus>(s.detail))).s(")");
  l.s(" snapshot state=").s(drive::state_text(static_cast<DriveState>(s.state))).s(" n=").i(s.n);
  l.s(" i_a_mA=").i(pu_to_mA(s.i_pu[0])).s(" i_b_mA=").i(pu_to_mA(s.i_pu[1])).s(" i_c_mA=").i(pu_to_mA(s.i_pu[2]));
  l.s(" v_bus_mV=").i(std::int64_t{s.v_bus_counts} * kBus_uV_per_count / 1000);
  l.s(" omega_mrad_s=").i((std::int64_t{s.omega_Q16} * 1000) >> 16).send();
}

[[gnu::cold]] void protect_report_later_fault(const drive::Drive& d, std::uint8_t k) {
  const drive::Shared& sh = d.shared;
  const auto f = static_cast<FaultCode>(sh.later[k]);
  Line l;
  l.s("fault later ").s(drive::fault_text(f)).s("; code=").i(static_cast<int>(f)).s(" in_fault=").i(sh.fault.load(std::memory_order_relaxed));
  l.s(" v_bus_mV=").i(std::int64_t{sh.later_v_bus_counts[k]} * kBus_uV_per_count / 1000).send();
}

const char* protect_start_refusal(bool hardware_overcurrent, bool run_without_hardware_overcurrent) {
  if (hardware_overcurrent || run_without_hardware_overcurrent) return nullptr;
  return "the board has no hardware overcurrent path (board file protection.hardware_overcurrent = false): a phase short "
         "the shunts cannot see would go on; set protection.run_without_hardware_overcurrent = true to run on the software checks alone";
}

}  // namespace hinf::app
