// The loss-of-synchronism monitor (sync.h) on the ISR's record. MAIN LOOP only.
#include "app/sync.h"

#include "app/protect.h"
#include "control/paper_designs.h"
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

SyncMonitor g_sync;
BusScaleMonitor g_bus;
std::uint32_t g_sync_seen = 0U;  // sequence number of the last record judged

}  // namespace

void sync_reset() {
  g_sync.reset();
  g_bus.reset();
  g_sync_seen = 0U;
}

// (cold: compiled for size, like the other main-loop code; it inlines the monitor's step)
[[gnu::cold]] void sync_background(drive::Drive& d) {
  RecordCopy s;
  std::uint32_t seq = 0U;
  if (!protect_read_sample(d, s, seq)) return;  // the ISR kept writing: next time
  if (s.state != DriveState::run) {
    g_sync.reset();
    g_bus.reset();
    g_sync_seen = seq;
    return;
  }
  if (seq == g_sync_seen) return;
  const std::uint32_t dn = seq - g_sync_seen;
  g_sync_seen = seq;
  const SyncCoefs& c = d.cfg.design == Design::paper || d.cfg.design == Design::paper_without_hinf ? kSyncPaper : kSyncMotor;
  const drive::PeriodRecord::Sync& y = s.rec.sync;
  BusModel m;
  m.r_hat_pu = s.rec.control.r_hat_pu;
  m.l_rel_q29 = s.rec.control.l_rel_q29;
  m.frame_known = d.cfg.angle != AngleSource::estimated;
  if (!m.frame_known) {
    if (g_sync.step(y.v_prev_pu, y.i_frame_pu, y.w_frame_Q16, c, dn)) protect_post(d, FaultCode::loss_of_sync, kSyncDetailFrame);
    m.frame_consistent = g_sync.aligned();
  }
  if (g_bus.step(y.v_prev_pu, y.i_frame_pu, y.w_frame_Q16, c, m, dn)) {
    // sensorless, F = phi |w_e| rests on the frame's own speed: a speed estimate off (a ghost frame)
    // scales it as a wrong bus reading would, so the trip is the frame's
    if (m.frame_known) {
      protect_post(d, FaultCode::bus_implausible, s.rec.measured.v_bus_counts);
    } else {
      protect_post(d, FaultCode::loss_of_sync, kSyncDetailScale);
    }
  }
}

}  // namespace hinf::app
