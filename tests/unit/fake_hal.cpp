// Test-only HAL back end (see fake_hal.h).
#include "fake_hal.h"

#include <algorithm>

#include "hal_host/nv.h"

namespace fake_hal {

State& s() {
  static State st;
  return st;
}
// Power-on state, the flash pages erased too (hal/host's NV back end: a test that reboots calls
// hinf::app::init() again without this, so the flash keeps what was saved).
void reset() {
  s() = State{};
  hinf::hal::g_probes = hinf::hal::ProbeBlock{};
  hinf::hal::host::nv_reset();
}
void send(const std::string& line) {
  for (char c : line) s().rx.push_back(static_cast<std::uint8_t>(c));
  s().rx.push_back('\n');
}
std::vector<std::string> take_lines() {
  std::vector<std::string> out;
  std::string& t = s().tx;
  std::size_t p;
  while ((p = t.find('\n')) != std::string::npos) {
    out.push_back(t.substr(0, p));
    t.erase(0, p + 1);
  }
  return out;
}
std::int32_t probe(hinf::hal::Probe p) { return hinf::hal::g_probes.value[static_cast<std::size_t>(p)]; }
void isr_done() {
  constexpr auto kState = hinf::hal::Probe::drive_state;
  if ((hinf::hal::g_probes.written & (1U << static_cast<unsigned>(kState))) != 0U) {
    s().events.push_back({Ev::probe_state, probe(kState), {}});
  }
  hinf::hal::g_probes.written = 0U;
}
long find(Ev kind, long from, std::int64_t value, const std::string& prefix) {
  const auto& e = s().events;
  for (long k = from; k < static_cast<long>(e.size()); ++k) {
    if (e[k].kind != kind) continue;
    if (value >= 0 && e[k].value != value) continue;
    if (!prefix.empty() && e[k].text.rfind(prefix, 0) != 0) continue;
    return k;
  }
  return -1;
}

}  // namespace fake_hal

namespace hinf::hal {
using fake_hal::Ev;
std::uint16_t pwm_arr_ticks() { return 4250; }
void pwm_write_compare(PwmCompare c) {
  fake_hal::s().last_compare = c;
  fake_hal::s().events.push_back({Ev::compare, c.a, {}});
}
AdcInjected adc_read_injected() { return fake_hal::s().adc; }
bool gates_enable() {
  const bool ok = !fake_hal::s().break_latched;
  if (ok) fake_hal::s().gates = true;
  fake_hal::s().events.push_back({Ev::gates_enable, ok ? 1 : 0, {}});
  return ok;
}
void gates_disable() {
  fake_hal::s().gates = false;
  fake_hal::s().events.push_back({Ev::gates_disable, 0, {}});
}
bool gates_enabled() { return fake_hal::s().gates; }
void watchdog_kick() { ++fake_hal::s().watchdog_kicks; }
bool break_latched() { return fake_hal::s().break_latched; }
void break_clear() {
  fake_hal::s().break_latched = false;
  fake_hal::s().events.push_back({Ev::break_clear, 0, {}});
}
std::uint32_t time_us() { return fake_hal::s().now_us; }
std::uint32_t position_sensor_q32() { return fake_hal::s().theta_q32; }
bool position_sensor_present() { return fake_hal::s().has_position_sensor; }
std::size_t stream_read(std::uint8_t* dst, std::size_t max) {
  auto& rx = fake_hal::s().rx;
  const std::size_t n = std::min(max, rx.size());
  for (std::size_t k = 0; k < n; ++k) {
    dst[k] = rx.front();
    rx.pop_front();
  }
  return n;
}
std::size_t stream_write(const std::uint8_t* src, std::size_t len) {
  const std::string t(reinterpret_cast<const char*>(src), len);
  fake_hal::s().tx += t;
  fake_hal::s().events.push_back({Ev::stream_write, 0, t});
  return len;
}
ProbeBlock g_probes{};
}  // namespace hinf::hal
