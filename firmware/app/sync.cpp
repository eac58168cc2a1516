// The loss-of-synchronism monitor (sync.h) on the ISR's record. MAIN LOOP only.
#include "app/sync.h"

#include "app/protect.h"
#include "control/paper_constants.h"
#include "motor/motor_config.h"
#include "units/per_unit.h"

namespace hinf::app {
namespace {

// Each design's motor: pi and robust run the compiled-in motor (robust.toml's), paper the 359 mH
// motor of its table. 60 rad/s electrical minimum speed: phi w = 1.5 V, well above the residual
// dead-time error after compensation.
constexpr double kSyncMinSpeed_radps = 60.0;
constexpr SyncCoefs kSyncMotor =
    make_sync_coefs(motor::R_ohm, motor::L_H, motor::phi_Wb, pu::kIBase_A, pu::kVBase_V, kSyncMinSpeed_radps);
constexpr SyncCoefs kSyncPaper = make_sync_coefs(ctl::kPaper20kDesign.R_ohm, ctl::kPaper20kDesign.L_H,
                                                 ctl::kPaper20kDesign.phi_Wb, pu::kIBase_A, pu::kVBase_V, kSyncMinSpeed_radps);
static_assert(kSyncMotor.ok && kSyncPaper.ok, "sync monitor coefficients fit");

EmfMonitor g_emf;
std::uint32_t g_sync_seen = 0U;    // sequence number of the last record filtered
std::uint32_t g_sync_judged = 0U;  // ... and of the last one judged

// The up/down count of both tests: +periods when bad, -periods (down to 0) when good; saturates
// at kSyncTripPeriods. True when it trips.
bool count(std::uint16_t& n, bool bad, std::uint32_t periods) {
  const std::uint32_t up = std::uint32_t{n} + periods;
  n = bad ? static_cast<std::uint16_t>(up > kSyncTripPeriods ? kSyncTripPeriods : up)
          : static_cast<std::uint16_t>(n > periods ? n - periods : 0U);
  return n >= kSyncTripPeriods;
}
std::int32_t filter(std::int32_t y, std::int32_t x) { return fx::lowpass_q31(y, x, kSyncFilterLog2); }
std::int32_t abs32(std::int32_t v) { return v < 0 ? -v : v; }  // q31 saturates symmetric: no overflow
std::int32_t q12(std::int64_t v) { return fx::sat_q31(v) >> 19; }  // Q1.31 (saturated) -> Q1.12

}  // namespace

void EmfMonitor::filter_record(foc::DQ v_applied, foc::DQ i) {
  v_.d = filter(v_.d, v_applied.d);
  v_.q = filter(v_.q, v_applied.q);
  i_.d = filter(i_.d, i.d);
  i_.q = filter(i_.q, i.q);
}

EmfVerdict EmfMonitor::judge(std::int32_t w_e_Q16, const SyncCoefs& c, bool frame_known, std::uint32_t periods) {
  const foc::DQ i_prev = i_judged_;
  i_judged_ = i_;
  if (w_e_Q16 < c.w_min_Q16 && w_e_Q16 > -c.w_min_Q16) {  // too little EMF to judge
    lost_ = 0U;
    return EmfVerdict::ok;
  }
  // M = R i + L di + j X i (X = w_e L, Q8.23), Q1.31
  const std::int32_t ri_d = ctl::apply(i_.d, c.r_pu), ri_q = ctl::apply(i_.q, c.r_pu);
  const std::int32_t per = static_cast<std::int32_t>(periods);
  const std::int32_t x = ctl::apply(w_e_Q16, c.x_per_w);
  const std::int32_t ldi_d = ctl::apply(fx::sub_sat(i_.d, i_prev.d), c.l_per_ts) / per;
  const std::int32_t ldi_q = ctl::apply(fx::sub_sat(i_.q, i_prev.q), c.l_per_ts) / per;
  const std::int64_t md31 = std::int64_t{ri_d} + ldi_d - ((std::int64_t{x} * i_.q) >> 23);
  const std::int64_t mq31 = std::int64_t{ri_q} + ldi_q + ((std::int64_t{x} * i_.d) >> 23);
  const std::int32_t F = ctl::apply(w_e_Q16 >= 0 ? w_e_Q16 : -w_e_Q16, c.emf_per_w);
  // frame test on e = v - M
  bool aligned = true;
  if (!frame_known) {
    const std::int64_t ed = fx::sat_q31(v_.d - md31), eq = fx::sat_q31(v_.q - mq31);
    const std::int64_t eq_s = w_e_Q16 >= 0 ? eq : -eq, ed_abs = ed >= 0 ? ed : -ed;
    aligned = ed_abs <= eq_s;
    if (count(lost_, 4 * eq_s < F || !aligned, periods)) return EmfVerdict::frame_lost;
  }
  if (!aligned) return EmfVerdict::ok;  // the scale count holds
  // scale test, Q1.12
  const std::int32_t md = q12(md31), mq = q12(mq31), vd = q12(v_.d), vq = q12(v_.q), f = q12(F);
  const std::int32_t i1 = q12(std::int64_t{abs32(i_.d)} + abs32(i_.q));
  const std::int32_t r1 = q12(std::int64_t{abs32(ri_d)} + abs32(ri_q));
  const std::int32_t x1 = q12(((std::int64_t{abs32(x)} * i1) >> 4) + abs32(ldi_d) + abs32(ldi_q));  // Q8.23 x Q1.12 >> 4: Q1.31
  const std::int32_t u = ((r1 + x1) >> 1) + kUncertainFloor_q12;
  const std::int32_t vv = vd * vd + vq * vq;
  bool implausible = false;
  if (frame_known) {
    const std::int32_t nq = q12(w_e_Q16 >= 0 ? mq31 + F : mq31 - F);
    const std::int32_t nn = md * md + nq * nq;
    if (9 * u * u > nn) return EmfVerdict::ok;
    implausible = 9 * vv < 4 * nn || 4 * vv > 9 * nn;
  } else {
    const std::int32_t mm = md * md + mq * mq;
    if (8 * mm >= 7 * f * f || 9 * u * u > vv) return EmfVerdict::ok;
    const std::int32_t a = mm - f * f, b = vd * md + vq * mq;
    implausible = 4 * a - 12 * b + 9 * vv < 0 || 9 * a - 12 * b + 4 * vv > 0;
  }
  return count(scale_, implausible, periods) ? EmfVerdict::scale_implausible : EmfVerdict::ok;
}

EmfVerdict EmfMonitor::step(foc::DQ v_applied, foc::DQ i, std::int32_t w_e_Q16, const SyncCoefs& c,
                            bool frame_known, std::uint32_t periods) {
  filter_record(v_applied, i);
  return judge(w_e_Q16, c, frame_known, periods);
}

void sync_reset() {
  g_emf.reset();
  g_sync_seen = 0U;
  g_sync_judged = 0U;
}

void sync_background(drive::Drive& d, const RecordCopy& s, std::uint32_t seq) {
  if (s.state != DriveState::run) {
    g_emf.reset();
    g_sync_seen = g_sync_judged = seq;
    return;
  }
  if (seq == g_sync_seen) return;
  g_sync_seen = seq;
  const drive::PeriodRecord::Sync& y = s.rec.sync;
  g_emf.filter_record(y.v_prev_pu, y.i_frame_pu);
  const std::uint32_t dn = seq - g_sync_judged;
  if (dn < kSyncStridePeriods) return;
  g_sync_judged = seq;
  const SyncCoefs& c = d.cfg.design == Design::paper || d.cfg.design == Design::paper_without_hinf ? kSyncPaper : kSyncMotor;
  const bool frame_known = d.cfg.angle != AngleSource::estimated;
  const EmfVerdict v = g_emf.judge(y.w_frame_Q16, c, frame_known, dn);
  if (v == EmfVerdict::frame_lost) {
    protect_post(d, FaultCode::loss_of_sync, kSyncDetailFrame);
  } else if (v == EmfVerdict::scale_implausible && frame_known) {
    protect_post(d, FaultCode::bus_implausible, s.rec.measured.v_bus_counts);
  } else if (v == EmfVerdict::scale_implausible) {
    protect_post(d, FaultCode::loss_of_sync, kSyncDetailScale);  // sensorless: the frame's speed or the bus
  }
}

}  // namespace hinf::app
