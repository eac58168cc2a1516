// STM32G431 back end: the pieces beyond the HAL contract that main() and startup use.
//
// Timing note (TIM1): the ADC samples at the counter peak (TRGO2 = OC4REF at ARR - 1) and the ISR
// writes the compare preloads after it. With the shipped boards' timer.update_event = "peak"
// (RCR = 1, update event at the overflow only) they are transferred at the NEXT peak, so the
// voltage computed from sample k acts from sample k+1 to k+2: exactly the one-period delay the
// control laws are discretised for (host_sim models the same). The ISR must finish within one PWM
// period (<= 1500 instructions, about 9 us at 170 MHz with flash wait states, of 50 us). With
// "valley" (RCR = 0) the update comes at every extremum and the values act half a period after
// the sample (the app advances the inverse Park by 1.0 instead of 1.5 periods). The phase of the
// RCR = 1 update is checked at start (tim1_update_phase_ok in hal_stm32g4.cpp).
#pragma once

#include <cstdint>

namespace hinf::hal::stm32 {

// Clock tree, GPIO, TIM1 (outputs off), op-amps, time base, UART + DMA. Interrupts stay off.
void board_init();
// ADC calibration and arming, NVIC priorities and enables, global interrupt enable, watchdog.
// Called after hinf::app::init().
void start_interrupts();
// Main-loop housekeeping: UART TX DMA, receiver errors, watchdog refresh. Not interrupt context.
void main_loop_service();

}  // namespace hinf::hal::stm32
