// The command executor shared by the ASCII console and the framed protocol (executor.h).
// MAIN LOOP only. The logic is the one the ASCII console had inline (commands.cpp).
#include "app/executor.h"

#include "app/protect.h"

namespace hinf::app {

DriveState published_state(const Drive& d) {
  return static_cast<DriveState>(d.state_published.load(std::memory_order_acquire));
}

bool configurable(const Drive& d) {
  const DriveState s = published_state(d);
  return s == DriveState::idle || s == DriveState::fault;
}

ctl::PlanStatus service_speed_command(Drive& d) {
  if (!d.speed_cmd_pending) return ctl::PlanStatus::kOk;
  const std::uint8_t act = d.ref_active.load(std::memory_order_acquire);
  if (d.ref_pending.load(std::memory_order_relaxed) != act) return ctl::PlanStatus::kOk;  // the ISR has not taken the last one yet
  const std::uint8_t slot = act == kSlotPlan0 ? kSlotPlan1 : kSlotPlan0;
  constexpr std::uint32_t kLead = 40U;  // 2 ms: the plan starts in the future, at an exact state
  const std::uint32_t n_s = d.n_published.load(std::memory_order_acquire) + kLead;
  ctl::RefCursor c;
  const ctl::RefSample start = slot_sample(act, n_s, c);
  const ctl::PlanStatus st =
      ctl::plan_speed_command(start, n_s, d.speed_cmd_target_Q16, d.limits, kPwmPeriodsPerSecond, d.plan[slot - kSlotPlan0]);
  d.speed_cmd_pending = false;
  if (st != ctl::PlanStatus::kOk) return st;
  d.ref_pending.store(slot, std::memory_order_release);
  return ctl::PlanStatus::kOk;
}

ExecStatus exec_start(Drive& d) {
  if (published_state(d) != DriveState::idle) return ExecStatus::bad_state;
  if (d.constant_ref) {
    if (ctl::plan_speed_command(ctl::RefSample{0, 0, 0}, kRunStartPeriod, d.constant_target_Q16, d.limits, kPwmPeriodsPerSecond,
                                d.plan[0]) != ctl::PlanStatus::kOk)
      return ExecStatus::plan_failed;
    d.ref_pending.store(kSlotPlan0, std::memory_order_release);
  } else {
    d.ref_pending.store(d.ref_start_slot, std::memory_order_release);
  }
  d.req_start.store(true, std::memory_order_release);
  return ExecStatus::ok;
}

void exec_stop(Drive& d) { d.req_stop.store(true, std::memory_order_release); }
const char* exec_clear(Drive& d) {
  // only when the cause is gone (bus back inside its window with hysteresis, ...: protect.cpp)
  if (const char* why = protect_clear_refusal(static_cast<FaultCode>(d.fault.load(std::memory_order_acquire)))) return why;
  d.req_clear.store(true, std::memory_order_release);
  return nullptr;
}

ExecStatus exec_speed(Drive& d, std::int32_t w_Q16) {
  if (published_state(d) == DriveState::run) {
    d.speed_cmd_target_Q16 = w_Q16;
    d.speed_cmd_pending = true;
    return service_speed_command(d) == ctl::PlanStatus::kOk ? ExecStatus::ok : ExecStatus::plan_failed;
  }
  if (!configurable(d)) return ExecStatus::bad_state;
  d.constant_ref = true;
  d.constant_target_Q16 = w_Q16;
  return ExecStatus::ok;
}

ExecStatus exec_ref_zero(Drive& d) {
  if (!configurable(d)) return ExecStatus::bad_state;
  d.constant_ref = true;
  d.constant_target_Q16 = 0;
  return ExecStatus::ok;
}

ExecStatus exec_ref_paper31(Drive& d, bool rpm, std::int32_t scale_Q24) {
  if (!configurable(d)) return ExecStatus::bad_state;
  const std::uint8_t slot = rpm ? kSlotPaperRpm : kSlotPaperRad;
  d.scale_Q24[slot] = scale_Q24;
  d.ref_start_slot = slot;
  d.constant_ref = false;
  return ExecStatus::ok;
}

ExecStatus exec_ref_constant(Drive& d, std::int32_t w_Q16) {
  if (!configurable(d)) return ExecStatus::bad_state;
  d.constant_ref = true;
  d.constant_target_Q16 = w_Q16;
  return ExecStatus::ok;
}

ExecStatus exec_limits(Drive& d, ctl::RefLimits limits) {
  if (!configurable(d)) return ExecStatus::bad_state;
  d.limits = limits;
  return ExecStatus::ok;
}

}  // namespace hinf::app
