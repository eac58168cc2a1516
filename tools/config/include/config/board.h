// Board files (config/boards/*.toml): the one loader, used by the emulator and the firmware's
// header generator (schema: config/schemas.h).
#pragma once

#include <cstdint>
#include <string>

namespace hinf::config {

struct Board {
  std::string file;
  std::string name;
  double f_timer_Hz = 0, f_pwm_Hz = 0, dead_time_ns = 0;
  bool update_at_peak = true;  // timer.update_event: "peak" (RCR = 1) or "valley" (RCR = 0)
  int adc_bits = 12;
  double adc_vref_V = 0, adc_conversion_delay_ns = 0;
  double shunt_ohm = 0, amp_gain = 0, amp_offset_V = 0;
  double bus_divider = 0;
  double v_bus_nominal_V = 0, v_bus_max_V = 0, v_bus_min_V = 0, i_trip_A = 0, i_max_A = 0;
  // [protection]
  bool hardware_overcurrent = true;               // comparator -> break input exists
  bool run_without_hardware_overcurrent = false;  // `run` accepted without it
  double speed_max_rpm = 0, overspeed_rpm = 0;
  bool safe_state_active_short = false;           // safe_state = "active_short" (else "gates_off")
  double regen_limit_start_V = 0, regen_limit_full_V = 0;  // the regenerative current limit's band
  // derived
  std::uint16_t arr_ticks() const;  // f_timer / (2 f_pwm): the centre-aligned auto-reload value
  double dead_time_ticks() const;
  double conversion_delay_ticks() const;
  double adc_full_scale() const { return static_cast<double>((1 << adc_bits) - 1); }
  // Largest current the ADC measures: min(offset, vref - offset) / (gain * shunt).
  double current_full_scale_A() const;
};

// Throws ConfigError naming file, line and key (also for a combination of keys that cannot
// work: ARR not an integer, dead time or conversion longer than the period allows, a limit above
// what the ADC measures).
Board load_board(const std::string& path);

}  // namespace hinf::config
