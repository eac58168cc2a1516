// Replay back end of the HAL contract for the QEMU image (test only): the inputs of each ISR and
// main-loop call come from a recording (isr_replay_types.h); the outputs are captured for the
// comparison. Same contract semantics as hal/host for everything the recording covers.
#pragma once

#include <cstddef>
#include <cstdint>

#include "hal/hal.h"
#include "isr_replay_types.h"

namespace hinf::replay {

struct Captured {
  hal::PwmCompare cmp{0, 0, 0};
  std::uint32_t compare_writes = 0;
  bool moe = false;
  bool break_latched = false;
  // stream
  const std::uint8_t* rx = nullptr;   // recording's rx blob
  std::uint32_t rx_avail = 0;         // bytes made available so far
  std::uint32_t rx_pos = 0;           // bytes read so far
  const std::uint8_t* tx_expect = nullptr;
  std::uint32_t tx_expect_len = 0;
  std::uint32_t tx_written = 0;
  bool tx_mismatch = false;
  // inputs of the current ISR: ADC results, time base, sensor
  hal::AdcInjected adc{0, 0, 0, 0};
  std::uint32_t time_us = 0;
  std::uint32_t encoder_q32 = 0;
};

Captured& captured();
// Back to power-on (a new recording).
void replay_reset(const std::uint8_t* rx_blob);

}  // namespace hinf::replay
