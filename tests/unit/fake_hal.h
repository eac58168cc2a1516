// Test-only HAL back end: records the order of the calls the firmware app makes (gates, compare
// writes, stream writes, probes) and lets a test set the ADC samples, the encoder and the break.
#pragma once

#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "hal/hal.h"

namespace fake_hal {

enum class Ev { gates_disable, gates_enable, compare, stream_write, probe_state, break_clear };
struct Event {
  Ev kind;
  std::int64_t value;  // compare: a; probe_state: state; gates_enable: accepted
  std::string text;    // stream_write
};

struct State {
  std::vector<Event> events;
  hinf::hal::AdcInjected adc{2048, 2048, 2048, 2955};  // zero current, 48 V
  bool gates = false;
  bool break_latched = false;
  std::uint32_t theta_q32 = 0;
  bool has_position_sensor = true;  // hal::position_sensor_present
  std::uint32_t now_us = 0;
  std::deque<std::uint8_t> rx;
  std::string tx;  // everything written, for line parsing
  hinf::hal::PwmCompare last_compare{0, 0, 0};
  int watchdog_kicks = 0;
};
State& s();
void reset();  // also erases the emulated flash pages (hal_host/nv.h)
void send(const std::string& line);
// Lines written by the firmware since the last call.
std::vector<std::string> take_lines();
// The latest value of a probe channel (the HAL's probe block, hal/hal.h).
std::int32_t probe(hinf::hal::Probe p);
// After an ISR call: a drive_state probe written in it becomes a probe_state event (the state as
// the outside world sees it, after the call), and the block's written bits are cleared.
void isr_done();
// Index of the first event of a kind (optionally with a value / text prefix) at or after `from`; -1 if none.
long find(Ev kind, long from = 0, std::int64_t value = -1, const std::string& prefix = "");

}  // namespace fake_hal
