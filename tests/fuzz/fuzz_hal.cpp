// Minimal HAL back end for the libFuzzer targets (fuzz_hal.h).
#include "fuzz_hal.h"

#include <algorithm>
#include <atomic>
#include <cstring>
#include <type_traits>

#include "app/app_state.h"
#include "hal/hal.h"
#include "hal_host/nv.h"

namespace fuzz_hal {

State& s() {
  static State st;
  return st;
}
// Power-on state; the emulated flash erased too (each input starts from the same boot, even after
// an input that sent `save`).
void reset() {
  s() = State{};
  hinf::hal::host::nv_reset();
}

void feed(const std::uint8_t* p, std::size_t n) {
  s().rx.insert(s().rx.end(), p, p + n);
  while (s().rx_pos < s().rx.size()) hinf::app::background();
}

void isr_period() {
  s().now_us += 50U;
  hinf::app::isr_adc_eoc();
}

// The RUN state is deterministic (the same commands and ADC samples after init() every time), so
// it is computed once and copied back. App is trivially destructible and rebuilt in place by
// init() (main_loop.cpp); its atomics are lock free (plain words), so a byte copy of its storage
// is a copy of its state. The main loop's other state (protect, sync, console) is what init()
// left: go_run's own main-loop step only read the two command lines.
void go_run() {
  using hinf::app::App;
  static_assert(std::is_trivially_destructible_v<App>, "App is rebuilt in place (init)");
  static_assert(std::atomic<std::uint32_t>::is_always_lock_free && std::atomic<std::uint8_t>::is_always_lock_free &&
                    std::atomic<bool>::is_always_lock_free && std::atomic<std::int32_t>::is_always_lock_free,
                "the atomics in App are plain words");
  alignas(App) static unsigned char snap[sizeof(App)];
  static State hal_snap;
  static bool have = false;
  void* const live = &hinf::app::app();
  if (have) {
    std::memcpy(live, snap, sizeof(App));
    s().gates = hal_snap.gates;
    s().theta_q32 = hal_snap.theta_q32;
    s().now_us = hal_snap.now_us;
    return;
  }
  const char* cmds = "ref zero\nrun\n";
  feed(reinterpret_cast<const std::uint8_t*>(cmds), std::strlen(cmds));
  for (int k = 0; k < 7000 && hinf::app::app().drive.shared.state_published.load() != static_cast<std::uint8_t>(hinf::app::DriveState::run); ++k) {
    isr_period();
  }
  std::memcpy(snap, live, sizeof(App));
  hal_snap.gates = s().gates;
  hal_snap.theta_q32 = s().theta_q32;
  hal_snap.now_us = s().now_us;
  have = true;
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
std::uint32_t time_us() { return fuzz_hal::s().now_us; }
std::uint32_t position_sensor_q32() { return fuzz_hal::s().theta_q32 += 1000000U; }
bool position_sensor_present() { return true; }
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
ProbeBlock g_probes{};
void watchdog_kick() {}  // the fuzzers do not model the watchdog
}  // namespace hinf::hal
