// Host back end: definitions of the HAL contract on the emulated registers (registers.h).
#include <algorithm>

#include "hal/hal.h"
#include "hal_host/registers.h"

namespace hinf::hal {
// debug probes: the last value per channel and the channels written since reset
ProbeBlock g_probes{};
namespace host {
Registers g_registers;
void reset(std::uint16_t arr_ticks) {
  Registers& r = regs();
  r = Registers{};
  g_probes = ProbeBlock{};
  r.arr_ticks = arr_ticks;
}
}  // namespace host

std::uint16_t pwm_arr_ticks() { return host::regs().arr_ticks; }

void pwm_write_compare(PwmCompare cmp) {
  host::Registers& r = host::regs();
  // The timer clamps nothing: a compare above ARR keeps the output high (duty 1), like TIM1.
  r.ccr_preload = cmp;
  ++r.compare_writes;
}

AdcInjected adc_read_injected() { return host::regs().jdr; }

bool gates_enable() {
  host::Registers& r = host::regs();
  if (r.break_latched || r.wdg_expired) return false;
  r.moe = true;
  return true;
}
void gates_disable() { host::regs().moe = false; }
bool gates_enabled() { return host::regs().moe; }
bool break_latched() { return host::regs().break_latched; }
void break_clear() { host::regs().break_latched = false; }

void watchdog_kick() {
  host::Registers& r = host::regs();
  r.wdg_running = true;
  r.wdg_last_kick_us = r.now_us;
  ++r.wdg_kicks;
}

std::uint32_t time_us() { return host::regs().now_us; }
std::uint32_t position_sensor_q32() { return host::regs().encoder_q32; }
bool position_sensor_present() { return true; }

std::size_t stream_read(std::uint8_t* dst, std::size_t max) {
  auto& rx = host::regs().rx;
  const std::size_t n = std::min(max, rx.size());
  for (std::size_t k = 0; k < n; ++k) {
    dst[k] = rx.front();
    rx.pop_front();
  }
  return n;
}
std::size_t stream_write(const std::uint8_t* src, std::size_t len) {
  host::Registers& r = host::regs();
  const std::size_t room = r.tx_capacity > r.tx.size() ? r.tx_capacity - r.tx.size() : 0;
  const std::size_t n = std::min(len, room);
  r.tx.insert(r.tx.end(), src, src + n);
  return n;
}

}  // namespace hinf::hal
