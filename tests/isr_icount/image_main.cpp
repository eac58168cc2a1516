// Benchmark image (not a test): the firmware application's ISR (hinf::app::isr_adc_eoc, the
// Cortex-M4 build of hinf_fw_app) on QEMU mps2-an386, 7000 PWM periods from `run` with a
// constant reference of 100 rad/s: idle, offset calibration, alignment, then RUN from period
// 6001, whose first 300 periods are a C^2 blend (the reference generator's longest path).
// The HAL here is a minimal test double (loads and stores, like the MCU's register accesses);
// the ADC returns a 0.3 A current vector rotating with the encoder angle. The currents do not
// follow the PI law's commands, so the law saturates and the voltage limit's square root runs
// every period: the RUN count is the limited (worst) path. run.sh builds and counts.
#include <cstdint>
#include <cstring>
#include "fixed/angle.h"
#include "hal/hal.h"
#include "semihosting.h"

namespace th {
hinf::hal::AdcInjected adc{2048, 2048, 2048, 3097};
std::uint32_t theta = 0;
bool gates = false;
const char* cmds = "ref constant rad_s 100\nrun\n";  // RUN starts with a 300-period blend (worst reference path)
std::size_t pos = 0;
}
namespace hinf::hal {
std::uint16_t pwm_arr_ticks() { return 4250; }
volatile std::uint16_t ccr[3];
void pwm_write_compare(PwmCompare c) { ccr[0] = c.a; ccr[1] = c.b; ccr[2] = c.c; }
AdcInjected adc_read_injected() { return th::adc; }
bool gates_enable() { th::gates = true; return true; }
void gates_disable() { th::gates = false; }
bool gates_enabled() { return th::gates; }
bool break_latched() { return false; }
void break_clear() {}
std::uint32_t time_us() { return 0; }
void watchdog_kick() {}
std::uint32_t position_sensor_q32() { return th::theta; }
std::size_t stream_read(std::uint8_t* dst, std::size_t max) {
  std::size_t n = 0;
  while (th::cmds[th::pos] && n < max) dst[n++] = static_cast<std::uint8_t>(th::cmds[th::pos++]);
  return n;
}
std::size_t stream_write(const std::uint8_t*, std::size_t len) { return len; }
volatile std::int32_t probes[16];
void probe(Probe ch, std::int32_t v) { probes[static_cast<int>(ch)] = v; }
}  // namespace hinf::hal

extern "C" __attribute__((noinline)) void isr_call() { hinf::app::isr_adc_eoc(); }

int main() {
  hinf::app::init();
  hinf::app::background();
  // 0.3 A rotating at 500 rad/s electrical: i = 0.3 A ~ 307 counts
  for (std::uint32_t k = 0; k < 7000U; ++k) {
    th::theta += 341782638U;  // 0.0796 turn per period (any rotation will do)
    const hinf::fx::SinCos sc = hinf::fx::sincos(th::theta + 0x40000000U);
    const std::int32_t a = static_cast<std::int32_t>((static_cast<std::int64_t>(sc.cos) * 307) >> 31);
    const hinf::fx::SinCos sb = hinf::fx::sincos(th::theta + 0x40000000U - 0x55555555U);
    const std::int32_t b = static_cast<std::int32_t>((static_cast<std::int64_t>(sb.cos) * 307) >> 31);
    th::adc.i_a_counts = static_cast<std::uint16_t>(2048 + a);
    th::adc.i_b_counts = static_cast<std::uint16_t>(2048 + b);
    th::adc.i_c_counts = static_cast<std::uint16_t>(2048 - a - b);
    isr_call();
    hinf::app::background();
  }
  hinf::semi::write0("done\n");
  return 0;
}
