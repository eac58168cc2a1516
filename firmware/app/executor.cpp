// The command executor shared by the ASCII console and the framed protocol (executor.h).
// MAIN LOOP only. The logic is the one the ASCII console had inline (commands.cpp).
#include "app/executor.h"

#include "app/protect.h"
#include "drive/setpoint.h"
#include "units/per_unit.h"

namespace hinf::app {

DriveState published_state(const App& a) {
  return static_cast<DriveState>(a.drive.shared.state_published.load(std::memory_order_acquire));
}

bool configurable(const App& a) {
  const DriveState s = published_state(a);
  return s == DriveState::idle || s == DriveState::fault;
}

ctl::PlanStatus service_speed_command(App& a) {
  if (!a.speed_cmd_pending) return ctl::PlanStatus::kOk;
  drive::Shared& sh = a.drive.shared;
  const std::uint8_t act = sh.ref_active.load(std::memory_order_acquire);
  if (sh.ref_pending.load(std::memory_order_relaxed) != act) return ctl::PlanStatus::kOk;  // the ISR has not taken the last one yet
  const std::uint8_t slot = act == drive::kSlotPlan0 ? drive::kSlotPlan1 : drive::kSlotPlan0;
  constexpr std::uint32_t kLead = 40U;  // 2 ms: the plan starts in the future, at an exact state
  const std::uint32_t n_s = sh.n_published.load(std::memory_order_acquire) + kLead;
  ctl::RefCursor c;
  const ctl::RefSample start = drive::slot_sample(a.drive.cfg, act, n_s, c);
  const ctl::PlanStatus st = ctl::plan_speed_command(start, n_s, a.speed_cmd_target_Q16, a.limits, pu::kPwmPeriodsPerSecond,
                                                     a.drive.cfg.plan[slot - drive::kSlotPlan0]);
  a.speed_cmd_pending = false;
  if (st != ctl::PlanStatus::kOk) return st;
  sh.ref_pending.store(slot, std::memory_order_release);
  return ctl::PlanStatus::kOk;
}

ExecStatus exec_start(App& a) {
  if (published_state(a) != DriveState::idle) return ExecStatus::bad_state;
  drive::Shared& sh = a.drive.shared;
  if (a.constant_ref) {
    if (ctl::plan_speed_command(ctl::RefSample{0, 0, 0}, drive::kRunStartPeriod, a.constant_target_Q16, a.limits,
                                pu::kPwmPeriodsPerSecond, a.drive.cfg.plan[0]) != ctl::PlanStatus::kOk)
      return ExecStatus::plan_failed;
    sh.ref_pending.store(drive::kSlotPlan0, std::memory_order_release);
  } else {
    sh.ref_pending.store(a.ref_start_slot, std::memory_order_release);
  }
  sh.req_start.store(true, std::memory_order_release);
  return ExecStatus::ok;
}

void exec_stop(App& a) { a.drive.shared.req_stop.store(true, std::memory_order_release); }
const char* exec_clear(App& a) {
  // only when the cause is gone (bus back inside its window with hysteresis, ...: protect.cpp)
  const auto f = static_cast<FaultCode>(a.drive.shared.fault.load(std::memory_order_acquire));
  if (const char* why = protect_clear_refusal(a.drive, f)) return why;
  a.drive.shared.req_clear.store(true, std::memory_order_release);
  return nullptr;
}

ExecStatus exec_speed(App& a, std::int32_t w_Q16) {
  if (published_state(a) == DriveState::run) {
    a.speed_cmd_target_Q16 = w_Q16;
    a.speed_cmd_pending = true;
    return service_speed_command(a) == ctl::PlanStatus::kOk ? ExecStatus::ok : ExecStatus::plan_failed;
  }
  if (!configurable(a)) return ExecStatus::bad_state;
  a.constant_ref = true;
  a.constant_target_Q16 = w_Q16;
  return ExecStatus::ok;
}

ExecStatus exec_ref_zero(App& a) {
  if (!configurable(a)) return ExecStatus::bad_state;
  a.constant_ref = true;
  a.constant_target_Q16 = 0;
  return ExecStatus::ok;
}

ExecStatus exec_ref_paper31(App& a, bool rpm, std::int32_t scale_Q24) {
  if (!configurable(a)) return ExecStatus::bad_state;
  const std::uint8_t slot = rpm ? drive::kSlotPaperRpm : drive::kSlotPaperRad;
  a.drive.cfg.scale_Q24[slot] = scale_Q24;
  a.ref_start_slot = slot;
  a.constant_ref = false;
  return ExecStatus::ok;
}

ExecStatus exec_ref_constant(App& a, std::int32_t w_Q16) {
  if (!configurable(a)) return ExecStatus::bad_state;
  a.constant_ref = true;
  a.constant_target_Q16 = w_Q16;
  return ExecStatus::ok;
}

ExecStatus exec_limits(App& a, ctl::RefLimits limits) {
  if (!configurable(a)) return ExecStatus::bad_state;
  a.limits = limits;
  return ExecStatus::ok;
}

}  // namespace hinf::app
