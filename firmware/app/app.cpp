// The ISR (hinf::app::isr_adc_eoc) as HAL glue around the drive's hardware-free period
// (drive/step.h), and the application's state. The same code runs in the emulator (hal/host)
// and on the MCU. Start-up and main loop: main_loop.cpp; commands: commands.cpp, frames.cpp;
// protections: protect.cpp, sync.cpp; state: app_state.h.
#include <new>
#include <type_traits>

#include "app/app_state.h"
#include "app/frames.h"
#include "app/hal_power.h"
#include "app/unit_coefs.h"
#include "drive/step.h"
#include "hal/hal.h"
#include "units/per_unit.h"

namespace hinf::app {
namespace {

namespace hal = hinf::hal;

// The application's state: constructed by init() (the back end calls it before the first
// interrupt) in zero-initialised storage, so the image carries no copy of its power-on values.
alignas(App) unsigned char g_app_storage[sizeof(App)];

// x * c for a coefficient |c| < 1: round(x m / 2^shift), cannot overflow (no saturation).
// CALLED IN INTERRUPT CONTEXT.
template <const ctl::Coef& C>
std::int32_t to_unit(std::int32_t x) {
  static_assert(C.shift > 30U && C.m < (1 << 30) && C.m > -(1 << 30), "|coefficient| < 1");
  return static_cast<std::int32_t>(fx::rshift_round(std::int64_t{x} * C.m, C.shift));
}

// Read ADC: the injected results, the encoder (angle source `true` only: a sensorless run never
// reads the sensor), the PWM full scale. CALLED IN INTERRUPT CONTEXT.
drive::Inputs read_inputs(const drive::Config& cfg) {
  drive::Inputs in;
  // (the ADC last: its four counts go straight into the measure stage, not across two calls)
  in.sensor_q32 = cfg.angle == AngleSource::sensor ? hal::position_sensor_q32() : 0U;
  in.arr_ticks = hal::pwm_arr_ticks();
  const hal::AdcInjected adc = hal::adc_read_injected();
  in.i_counts[0] = adc.i_a_counts;
  in.i_counts[1] = adc.i_b_counts;
  in.i_counts[2] = adc.i_c_counts;
  in.v_bus_counts = adc.v_bus_counts;
  return in;
}

// Publish, probes: every period the channels the emulator's metrics and the tests read (frame
// angle, speed and current references, state, voltage-limit flag); round robin, one per period,
// the diagnostic channels (d/q currents and voltages, speed estimate, user0), each refreshed
// every 6 periods (0.3 ms at 20 kHz; the framed telemetry carries them at any rate): five unit
// conversions a period fewer than publishing all eleven. CALLED IN INTERRUPT CONTEXT.
void publish_probes(const drive::PeriodRecord::Control& c, DriveState state, std::uint8_t& rr) {
  hal::probe(hal::Probe::theta_hat_q32, static_cast<std::int32_t>(c.theta_q32));
  hal::probe(hal::Probe::omega_ref_mrad_s, to_unit<kQ16ToMilli>(c.w_ref_Q16));
  hal::probe(hal::Probe::i_ref_uA, to_unit<kPuToMicroamp>(c.i_ref_pu));
  hal::probe(hal::Probe::drive_state, static_cast<std::int32_t>(state));
  hal::probe(hal::Probe::user1, c.limited ? 1 : 0);  // voltage limit active (0/1)
  switch (rr) {
    case 0U: hal::probe(hal::Probe::i_d_uA, to_unit<kPuToMicroamp>(c.i_dq_pu.d)); break;
    case 1U: hal::probe(hal::Probe::i_q_uA, to_unit<kPuToMicroamp>(c.i_dq_pu.q)); break;
    case 2U: hal::probe(hal::Probe::v_d_mV, to_unit<kPuToMillivolt>(c.v_dq_pu.d)); break;
    case 3U: hal::probe(hal::Probe::v_q_mV, to_unit<kPuToMillivolt>(c.v_dq_pu.q)); break;
    case 4U: hal::probe(hal::Probe::omega_hat_mrad_s, to_unit<kQ16ToMilli>(c.w_hat_Q16)); break;
    default: hal::probe(hal::Probe::user0, to_unit<kPuToMicroamp>(c.i_cmd_pu)); break;  // q current command (align: d), uA
  }
  rr = rr >= 5U ? 0U : static_cast<std::uint8_t>(rr + 1U);
  if (c.l_rel_q29 != 0) {  // a law with parameter estimates (robust_adapt): every period
    hal::probe(hal::Probe::r_hat_mohm, to_unit<kPuOhmToMilliohm>(c.r_hat_pu));
    hal::probe(hal::Probe::l_hat_nH, to_unit<kQ29ToNanohenry>(c.l_rel_q29));
  }
}

}  // namespace

App& app() { return *std::launder(static_cast<App*>(static_cast<void*>(g_app_storage))); }

// CALLED IN INTERRUPT CONTEXT: once per PWM period, end of the injected conversion. Never
// blocks; no division except the modulator's one 32-bit bus reciprocal (UDIV on Cortex-M4).
void isr_adc_eoc() {
  App& a = app();
  drive::Drive& d = a.drive;
  HalPower pw;
  const drive::Inputs in = read_inputs(d.cfg);               // read ADC
  const foc::Compare3 c = drive::step(d, in, pw);             // measure -> protections -> sequencer/law -> modulator
  hal::pwm_write_compare(hal::PwmCompare{c.a, c.b, c.c});     // write compare
  drive::finish(d, c, in.arr_ticks);                          // the law's state update; the record published
  publish_probes(d.record.control, d.isr.state, a.probe_rr);  // publish: probes
  telemetry_isr(a.frames, d.record, d.isr.omega_drive_Q16_radps, static_cast<std::uint8_t>(d.isr.state),
                d.shared.fault);                              // publish: framed telemetry snapshot (frames.h)
}

}  // namespace hinf::app
