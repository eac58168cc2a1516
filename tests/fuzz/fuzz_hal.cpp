// Minimal HAL back end for the libFuzzer targets (fuzz_hal.h).
#include "fuzz_hal.h"

#include <algorithm>
#include <cstring>

#include "app/app_state.h"
#include "hal/hal.h"

namespace fuzz_hal {

State& s() {
  static State st;
  return st;
}
void reset() { s() = State{}; }

void feed(const std::uint8_t* p, std::size_t n) {
  s().rx.insert(s().rx.end(), p, p + n);
  while (s().rx_pos < s().rx.size()) hinf::app::background();
}

void go_run() {
  const char* cmds = "ref zero\nrun\n";
  feed(reinterpret_cast<const std::uint8_t*>(cmds), std::strlen(cmds));
  for (int k = 0; k < 7000 && hinf::app::app().drive.shared.state_published.load() != static_cast<std::uint8_t>(hinf::app::DriveState::run); ++k) {
    hinf::app::isr_adc_eoc();
  }
}

}  // namespace fuzz_hal

namespace hinf::hal {
std::uint16_t pwm_arr_ticks() { return 4250; }
void pwm_write_compare(PwmCompare) {}
AdcInjected adc_read_injected() {
  const auto& st = fuzz_hal::s();
  return AdcInjected{st.i_counts[0], st.i_counts[1], st.i_counts[2], st.v_bus_counts};
}
bool gates_enable() {
  if (fuzz_hal::s().break_latched) return false;
  fuzz_hal::s().gates = true;
  return true;
}
void gates_disable() { fuzz_hal::s().gates = false; }
bool gates_enabled() { return fuzz_hal::s().gates; }
bool break_latched() { return fuzz_hal::s().break_latched; }
void break_clear() { fuzz_hal::s().break_latched = false; }
std::uint32_t time_us() { return 0; }
std::uint32_t position_sensor_q32() { return fuzz_hal::s().theta_q32 += 1000000U; }
std::size_t stream_read(std::uint8_t* dst, std::size_t max) {
  auto& st = fuzz_hal::s();
  const std::size_t n = std::min(max, st.rx.size() - st.rx_pos);
  if (n != 0U) std::memcpy(dst, st.rx.data() + st.rx_pos, n);
  st.rx_pos += n;
  return n;
}
std::size_t stream_write(const std::uint8_t* src, std::size_t len) {
  auto& st = fuzz_hal::s();
  const std::size_t n = std::min(len, st.tx_capacity_per_write);
  st.tx.insert(st.tx.end(), src, src + n);
  return n;
}
void probe(Probe, std::int32_t) {}
void watchdog_kick() {}  // the fuzzers do not model the watchdog
}  // namespace hinf::hal
