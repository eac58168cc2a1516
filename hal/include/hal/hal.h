// The HAL contract: the few leaf operations the firmware's ISR and main loop need.
//
// Facade pattern, link-time choice: this header only DECLARES free functions in hinf::hal; each
// back end (hal/host for the emulator, hal/stm32g4 for the MCU) DEFINES them. No virtual call,
// no template parameter and no #ifdef in firmware/: the build links exactly one back end.
// Freestanding C++17: no heap, no exceptions, no floating point.
//
// ISR entry (the other direction): the firmware application PROVIDES
//     void hinf::app::isr_adc_eoc();   // CALLED IN INTERRUPT CONTEXT
// and the back end calls it at the end of the injected ADC conversion that the timer starts at
// the counter peak (on the MCU from the ADC1_2 interrupt vector; in the emulator at
// trigger instant + conversion delay, lock-step with the emulated PWM). The application also
// provides hinf::app::init() (called once before the first interrupt) and
// hinf::app::background() (main-loop step, called repeatedly outside interrupt context).
//
// Timing contract (both back ends):
//  * pwm_write_compare() writes the PRELOAD (shadow) registers; the values take effect at the
//    next update event (counter valley). Written in PWM period k -> applied in period k + 1.
//  * adc_read_injected() returns the samples taken at the last counter peak (the trigger
//    instant), i.e. in the middle of the low-side conduction of a centre-aligned period.
//  * gates_disable() and a break event act at once (not at the update event).
#pragma once

#include <cstddef>
#include <cstdint>

namespace hinf::hal {

// Raw injected-channel results, right-aligned ADC counts (0 .. 2^bits - 1). Scaling to amperes
// and volts is the firmware's job with the board constants (board/board_config.h).
struct AdcInjected {
  std::uint16_t i_a_counts;
  std::uint16_t i_b_counts;
  std::uint16_t i_c_counts;
  std::uint16_t v_bus_counts;
};

// Compare values of the three legs, 0 .. pwm_arr_ticks(). PWM mode 1, centre-aligned: the high
// side of leg x is on while the counter is below compare_x: duty_x = compare_x / ARR.
struct PwmCompare {
  std::uint16_t a;
  std::uint16_t b;
  std::uint16_t c;
};

// ---- PWM timer (TIM1) -------------------------------------------------------------------
// Auto-reload value: the counter runs 0 -> ARR -> 0; one PWM period = 2 * ARR timer ticks.
std::uint16_t pwm_arr_ticks();
// Writes the three preload compare registers (applied at the next update event).
// CALLED IN INTERRUPT CONTEXT (normally from isr_adc_eoc).
void pwm_write_compare(PwmCompare cmp);

// ---- ADC --------------------------------------------------------------------------------
// The injected results of the conversion that raised the current end-of-conversion interrupt.
// CALLED IN INTERRUPT CONTEXT.
AdcInjected adc_read_injected();

// ---- Power stage ------------------------------------------------------------------------
// Main output enable (MOE). Enabling is refused (returns false) while the break latch is set.
bool gates_enable();
// All six switches off at once; the bridge conducts through its diodes only.
void gates_disable();
bool gates_enabled();
// Break input latch (hardware overcurrent or external fault): when set, the outputs were forced
// off within the same timer tick and stay off until break_clear() and gates_enable().
bool break_latched();
void break_clear();

// ---- Watchdog ---------------------------------------------------------------------------
// Kicked by the firmware's main loop (protect_background), never by the ISR. The first kick
// starts it where the back end does not start it at reset. Timeout about 50 ms on both back ends
// (STM32: IWDG, LSI/8, reload 200; host: the emulated IWDG in hal/host, which forces the gates
// off and latches `watchdog_expired` when it runs out). The STM32 back end refreshes only while
// the PWM ISR is still running (both loops alive). Not interrupt context.
void watchdog_kick();

// ---- Time base --------------------------------------------------------------------------
// Free-running microseconds since reset; wraps modulo 2^32 (about 71.6 minutes).
std::uint32_t time_us();

// ---- Position sensor --------------------------------------------------------------------
// Rotor electrical angle as an encoder would give it, binary angle (one electrical turn = 2^32).
// Used only for the `true` angle source; the sensorless firmware does not call it.
std::uint32_t position_sensor_q32();
// Whether the hardware has the sensor (the emulator's encoder: yes; neither STM32 board: no).
// Without it the firmware boots sensorless and refuses the `true` angle source and the design
// that needs it (pi). Main loop.
bool position_sensor_present();

// ---- Byte stream (commands in, telemetry out; a UART on the board) -----------------------
// Non-blocking. read: copies up to max bytes received so far, returns how many. write: queues
// up to len bytes, returns how many were accepted (the rest is dropped by the caller's choice).
std::size_t stream_read(std::uint8_t* dst, std::size_t max);
std::size_t stream_write(const std::uint8_t* src, std::size_t len);

// ---- Debug probe (telemetry hook) ---------------------------------------------------------
// The firmware publishes internal signals every PWM period (theta_hat, omega_ref, i_ref,
// drive_state, user1) or round robin (the diagnostic rest, each every few periods: see
// firmware/app/app.cpp publish). The emulator records the last
// value of each channel per period into its trace; the MCU back end keeps the latest value of
// each channel in RAM for a debugger. Integer units are fixed per channel (see the enumerators),
// so no floating point crosses the contract.
enum class Probe : std::uint8_t {
  theta_hat_q32 = 0,   // estimated electrical angle used by Park, binary angle (cast to int32)
  omega_ref_mrad_s,    // speed reference the firmware follows, mrad/s (mechanical)
  i_ref_uA,            // virtual current reference i*, microamperes
  i_d_uA,              // measured d current in the firmware's frame, microamperes
  i_q_uA,              // measured q current in the firmware's frame, microamperes
  v_d_mV,              // commanded d voltage, millivolts
  v_q_mV,              // commanded q voltage, millivolts
  omega_hat_mrad_s,    // firmware's speed estimate, mrad/s
  drive_state,         // firmware state-machine code (firmware-defined)
  user0,               // free for experiments
  user1,
  r_hat_mohm,          // the law's resistance estimate, milliohm (robust_adapt; not written otherwise)
  l_hat_nH,            // the law's inductance estimate, nanohenry (robust_adapt; not written otherwise)
  count_               // number of channels (not a channel)
};

// The latest value of every channel and which channels were written. Each back end defines the
// one block (g_probes); the firmware stores into it directly: a probe is one store, and the
// `written` bits of one period's probes merge into one read-modify-write (no call per channel:
// ~85 Cortex-M4 instructions a period fewer than a call per value). A back end that reads per
// period clears `written` before the call. Written in interrupt context only.
struct ProbeBlock {
  std::int32_t value[static_cast<std::size_t>(Probe::count_)];
  std::uint32_t written;  // bit k: channel k written (since the back end last cleared it)
};
extern ProbeBlock g_probes;
// CALLED IN INTERRUPT CONTEXT (and by the emulator's stand-in application).
inline void probe(Probe channel, std::int32_t value) {
  g_probes.value[static_cast<std::size_t>(channel)] = value;
  g_probes.written |= 1U << static_cast<unsigned>(channel);
}

}  // namespace hinf::hal

namespace hinf::app {
// Provided by the firmware application (or the emulator's stand-in), called by the back end.
void init();
// CALLED IN INTERRUPT CONTEXT: end of the injected ADC conversion, once per PWM period.
void isr_adc_eoc();
// Main-loop step (commands, slow tasks); never called in interrupt context.
void background();
}  // namespace hinf::app
