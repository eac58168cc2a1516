// Host back end of the HAL: the emulated peripheral registers behind hinf::hal::*.
//
// The firmware (or the stand-in) sees only hal/hal.h. The emulator (host_sim) owns the
// peripheral BEHAVIOUR (counter, preload transfer at the update event, ADC sampling, break) and
// reads/writes these registers between calls into the application, lock-step: nothing here runs
// on its own, and nothing is paced by the wall clock. Single-threaded by design.
#pragma once

#include <array>
#include <cstdint>
#include <deque>

#include "hal/hal.h"

namespace hinf::hal::host {

inline constexpr std::size_t kProbeCount = static_cast<std::size_t>(Probe::count_);

struct Registers {
  // TIM1
  std::uint16_t arr_ticks = 4250;
  PwmCompare ccr_preload{0, 0, 0};  // written by the firmware, transferred at the update event
  std::uint32_t compare_writes = 0;  // number of pwm_write_compare calls (diagnostics)
  bool moe = false;                  // main output enable
  bool break_latched = false;
  // ADC injected data registers (JDR1..4) of the last conversion
  AdcInjected jdr{0, 0, 0, 0};
  // time base and encoder, refreshed by the emulator before each call into the application
  std::uint32_t now_us = 0;
  std::uint32_t encoder_q32 = 0;
  // byte stream: rx = emulator -> firmware, tx = firmware -> emulator
  std::deque<std::uint8_t> rx;
  std::deque<std::uint8_t> tx;
  std::size_t tx_capacity = 4096;  // like a UART ring buffer: writes beyond it are refused
  // (the debug probes: hal::g_probes, the contract's block; reset() clears it with these)
  // emulated IWDG: started by the first watchdog_kick(); the emulator checks the timeout each
  // period and, when it expires, forces the gates off and sets wdg_expired (gates stay refused:
  // on the MCU the watchdog resets the chip)
  bool wdg_running = false;
  bool wdg_expired = false;
  std::uint32_t wdg_last_kick_us = 0;
  std::uint32_t wdg_timeout_us = 50000;  // as the STM32 back end (LSI 32 kHz / 8, reload 200)
  std::uint32_t wdg_kicks = 0;
};

// The one register file of the process (the emulator is single-instance by construction).
extern Registers g_registers;
inline Registers& regs() { return g_registers; }
// Back to power-on state (tests, a new run).
void reset(std::uint16_t arr_ticks);

}  // namespace hinf::hal::host
