// Start-up (hinf::app::init) and the main-loop step (hinf::app::background). NOT interrupt
// context.
#include <new>
#include <type_traits>

#include "app/app_state.h"
#include "app/hal_power.h"
#include "app/params.h"
#include "app/identify.h"
#include "app/protect.h"
#include "app/sync.h"
#include "drive/image.h"
#include "drive/laws.h"
#include "drive/modulator.h"
#include "drive/sequencer.h"
#include "drive/setpoint.h"
#include "hal/hal.h"

namespace hinf::app {

void init() {
  hal::gates_disable();
  // the power-on state (App's storage: app.cpp); trivially destructible, so no destructor to run
  static_assert(std::is_trivially_destructible_v<App>, "init() rebuilds App over the old one");
  App& a = *new (&app()) App{};
  drive::Drive& d = a.drive;
  // without a position sensor (or pi) the drive boots with the image's sensorless design
  if ((!hal::position_sensor_present() || !drive::in_image(Design::pi)) && drive::in_image(drive::kSensorlessDefault)) {
    d.cfg.design = drive::kSensorlessDefault;
    d.cfg.angle = AngleSource::estimated;
  }
  drive::reset_laws(d.laws, d.cfg.design, d.cfg.angle);
  const foc::Compare3 mid = drive::zero_vector(hal::pwm_arr_ticks());
  hal::pwm_write_compare(hal::PwmCompare{mid.a, mid.b, mid.c});
  protect_reset();
  sync_reset();
  console_reset();
  params::load_at_boot(a);  // before the boot command batch: a command overrides a saved value
  poll_commands();
  // Boot check of every shipped gain table (drive/tables_check.h: CRC-32, format, grid;
  // paper_20k must carry the tool's discrete-loop flag), after the boot command batch (a test may
  // inject a corruption). A failure faults the drive (it cannot run); only checked tables are
  // scheduled.
  if (const FaultCode f = protect_boot_check(d.isr.fault_detail); f != FaultCode::none) {
    HalPower pw;
    drive::enter_fault(d, f, pw);
    return;
  }
  a.tables_ok = true;
  // the published buffers hold the gains at omega* = 0 / i* = 0 before anything runs
  drive::schedule_gains(d.gains, d.shared, Design::paper);
  drive::schedule_gains(d.gains, d.shared, Design::robust);
  drive::schedule_gains(d.gains, d.shared, Design::robust_adapt);
}

void background() {
  App& a = app();
  drive::Drive& d = a.drive;
  poll_commands();
  RecordCopy rec;
  std::uint32_t seq = 0U;
  if (protect_background(d, rec, seq)) sync_background(d, rec, seq);  // else the ISR kept writing: next pass
  identify_background(a);
  if (a.tables_ok) drive::schedule_gains(d.gains, d.shared, d.cfg.design);
  report_events();
  drive::ref_ahead(d);  // last: after every command of this pass (drive/setpoint.h)
}

}  // namespace hinf::app
