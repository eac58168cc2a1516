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
};
State& s();
void reset();
// The firmware's state after init(): idle. go_run(): ASCII `ref zero` + `run`, then ISR periods
// until the drive runs (offset calibration, alignment: 0.3 s of emulated periods).
void go_run();
// Queues bytes for the firmware and runs background() until it has read them all.
void feed(const std::uint8_t* p, std::size_t n);

}  // namespace fuzz_hal
