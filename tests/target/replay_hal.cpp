// Replay back end of the HAL contract (see replay_hal.h). Test code for the QEMU image.
#include "replay_hal.h"

#include <cstring>

#include "board/board_config.h"
#include "hal/nv.h"

namespace hinf::replay {
namespace {
Captured g_cap;
}
Captured& captured() { return g_cap; }
void replay_reset(const std::uint8_t* rx_blob) {
  g_cap = Captured{};
  g_cap.rx = rx_blob;
  hal::g_probes = hal::ProbeBlock{};
}
}  // namespace hinf::replay

namespace hinf::hal {

std::uint16_t pwm_arr_ticks() { return board::pwm_arr_ticks; }

void pwm_write_compare(PwmCompare cmp) {
  replay::Captured& c = replay::captured();
  c.cmp = cmp;
  ++c.compare_writes;
}

AdcInjected adc_read_injected() { return replay::captured().adc; }

bool gates_enable() {
  replay::Captured& c = replay::captured();
  if (c.break_latched) return false;
  c.moe = true;
  return true;
}
void gates_disable() { replay::captured().moe = false; }
bool gates_enabled() { return replay::captured().moe; }
bool break_latched() { return replay::captured().break_latched; }
void break_clear() { replay::captured().break_latched = false; }
void watchdog_kick() {}
std::uint32_t time_us() { return replay::captured().time_us; }
std::uint32_t position_sensor_q32() { return replay::captured().encoder_q32; }
bool position_sensor_present() { return true; }

std::size_t stream_read(std::uint8_t* dst, std::size_t max) {
  replay::Captured& c = replay::captured();
  std::size_t n = 0;
  while (n < max && c.rx_pos < c.rx_avail) dst[n++] = c.rx[c.rx_pos++];
  return n;
}

std::size_t stream_write(const std::uint8_t* src, std::size_t len) {
  replay::Captured& c = replay::captured();
  for (std::size_t k = 0; k < len; ++k) {
    if (c.tx_written >= c.tx_expect_len || c.tx_expect[c.tx_written] != src[k]) c.tx_mismatch = true;
    ++c.tx_written;
  }
  return len;
}

// The probes of each call (hal.h): isr_replay_main clears `written` before it and hashes the block.
ProbeBlock g_probes{};

// NV storage (hal/nv.h): two erased pages in RAM, as the STM32 image reserves; the replay never
// saves, so the boot reads the same empty record as the host run it was recorded from.
namespace {
std::uint8_t g_nv[2][kNvPageBytes];
bool g_nv_init = false;
void nv_init() {
  if (!g_nv_init) std::memset(g_nv, 0xFF, sizeof g_nv), g_nv_init = true;
}
}  // namespace
std::uint32_t nv_page_count() { return 2U; }
bool nv_erase(std::uint32_t page) {
  nv_init();
  if (page >= 2U) return false;
  std::memset(g_nv[page], 0xFF, kNvPageBytes);
  return true;
}
bool nv_program(std::uint32_t page, std::uint32_t offset, const std::uint8_t* src, std::size_t len) {
  nv_init();
  if (page >= 2U || offset % kNvWriteBytes || len % kNvWriteBytes || offset > kNvPageBytes || len > kNvPageBytes - offset) return false;
  std::memcpy(g_nv[page] + offset, src, len);
  return true;
}
bool nv_read(std::uint32_t page, std::uint32_t offset, std::uint8_t* dst, std::size_t len) {
  nv_init();
  if (page >= 2U || offset > kNvPageBytes || len > kNvPageBytes - offset) return false;
  std::memcpy(dst, g_nv[page] + offset, len);
  return true;
}

}  // namespace hinf::hal
