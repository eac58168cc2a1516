// Types of the per-board pin maps (hal/stm32g4/boards/<board>/hal_board/pins.h).
// The board file (config/boards/*.toml) carries the electrical constants; its schema
// (tools/config) accepts no pin table, so the pin maps live here, next to the back end that uses them.
#pragma once

#include <cstdint>

namespace hinf::hal::stm32 {

enum Port : std::uint8_t { PA = 0, PB = 1, PC = 2, PD = 3, PE = 4, PF = 5, PG = 6, kNoPort = 0xFF };

struct Pin {
  Port port;
  std::uint8_t pin;  // 0..15
  std::uint8_t af;   // alternate-function number (GPIOx_AFR), unused for GPIO/analog pins
};

// One injected channel: which ADC (1 or 2), which input channel number, and its pin (analog
// mode), or kNoPort for an internal channel (e.g. an on-chip op-amp output).
struct AdcInput {
  std::uint8_t adc;
  std::uint8_t channel;
  Pin pin;
};

enum class Uart : std::uint8_t { lpuart1, usart2 };

}  // namespace hinf::hal::stm32
