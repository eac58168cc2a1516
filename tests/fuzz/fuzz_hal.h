// Minimal HAL back end for the libFuzzer targets (tests/fuzz): no event log (fast), the byte
// stream fed from the fuzz input, the firmware's output kept for the targets' invariants.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace fuzz_hal {

struct State {
  std::vector<std::uint8_t> rx;  // what the firmware reads next
  std::size_t rx_pos = 0;
  std::vector<std::uint8_t> tx;  // everything the firmware wrote
  std::size_t tx_capacity_per_write = 1U << 20;  // smaller: stream_write accepts only part
  bool gates = false;
  bool break_latched = false;
  std::uint32_t theta_q32 = 0;
  std::uint16_t i_counts[3] = {2048, 2048, 2048};
  std::uint16_t v_bus_counts = 2955;
  std::uint32_t now_us = 0;  // hal::time_us(); the targets advance it (isr_period)
};
State& s();
void reset();
// The firmware's state after init(): idle. go_run(): the drive in RUN (ASCII `ref zero` + `run`,
// then ISR periods through offset calibration and alignment: 0.3 s, about 6000 periods). The first
// call runs them and keeps a copy of the application's state; later calls restore that copy
// (what init() + the same commands + the same periods give, without running them again).
void go_run();
// One PWM period: the clock advances 50 us, then the ISR.
void isr_period();
// Queues bytes for the firmware and runs background() until it has read them all.
void feed(const std::uint8_t* p, std::size_t n);

}  // namespace fuzz_hal
