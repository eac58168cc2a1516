#include "config/board.h"

#include <algorithm>
#include <cmath>

#include "config/reader.h"
#include "config/schemas.h"

namespace hinf::config {

std::uint16_t Board::arr_ticks() const { return static_cast<std::uint16_t>(std::lround(f_timer_Hz / (2.0 * f_pwm_Hz))); }
double Board::dead_time_ticks() const { return dead_time_ns * 1e-9 * f_timer_Hz; }
double Board::conversion_delay_ticks() const { return adc_conversion_delay_ns * 1e-9 * f_timer_Hz; }
double Board::current_full_scale_A() const {
  return std::min(amp_offset_V, adc_vref_V - amp_offset_V) / (amp_gain * shunt_ohm);
}

Board load_board(const std::string& path) {
  const Document doc(path, board_schema());
  Board b;
  b.file = path;
  b.name = doc.table("board").text("name");

  const Table t = doc.table("timer");
  b.f_timer_Hz = t.number("f_timer_Hz");
  b.f_pwm_Hz = t.number("f_pwm_Hz");
  b.dead_time_ns = t.number("dead_time_ns");
  b.update_at_peak = t.text("update_event") == "peak";
  const double arr = b.f_timer_Hz / (2 * b.f_pwm_Hz);
  if (std::fabs(arr - std::round(arr)) > 1e-9 || arr < 16 || arr > 65535) {
    t.fail("f_pwm_Hz", "f_timer_Hz / (2 f_pwm_Hz) = " + fmt(arr) + " must be an integer auto-reload value 16..65535");
  }
  const double period_ns = 1e9 / b.f_pwm_Hz;
  if (b.dead_time_ns >= 0.05 * period_ns) t.fail("dead_time_ns", "must be < 5 % of the PWM period (" + fmt(0.05 * period_ns) + " ns)");

  const Table a = doc.table("adc");
  b.adc_bits = static_cast<int>(a.integer("bits"));
  b.adc_vref_V = a.number("vref_V");
  b.adc_conversion_delay_ns = a.number("conversion_delay_ns");
  if (b.adc_conversion_delay_ns >= 0.4 * period_ns) {
    a.fail("conversion_delay_ns", "must be < 40 % of the PWM period (" + fmt(0.4 * period_ns) + " ns): the ISR must finish before the update event");
  }

  const Table c = doc.table("current_sense");
  b.shunt_ohm = c.number("shunt_ohm");
  b.amp_gain = c.number("amp_gain");
  b.amp_offset_V = c.number("amp_offset_V");
  if (!(b.amp_offset_V < b.adc_vref_V)) c.fail("amp_offset_V", "must be < adc.vref_V (" + fmt(b.adc_vref_V) + " V)");

  const Table bs = doc.table("bus_sense");
  b.bus_divider = bs.number("divider");

  const Table l = doc.table("limits");
  b.v_bus_nominal_V = l.number("v_bus_nominal_V");
  b.v_bus_max_V = l.number("v_bus_max_V");
  b.v_bus_min_V = l.number("v_bus_min_V");
  b.i_trip_A = l.number("i_trip_A");
  b.i_max_A = l.number("i_max_A");
  if (!(b.v_bus_min_V < b.v_bus_nominal_V && b.v_bus_nominal_V < b.v_bus_max_V)) {
    l.fail("v_bus_nominal_V", "must satisfy v_bus_min_V < nominal < v_bus_max_V");
  }
  if (b.bus_divider * b.v_bus_max_V > b.adc_vref_V) {
    bs.fail("divider", "limits.v_bus_max_V = " + fmt(b.v_bus_max_V) + " V would saturate the ADC (divider * v_bus_max_V > vref_V)");
  }
  if (b.i_max_A > b.i_trip_A) l.fail("i_max_A", "must be <= i_trip_A (" + fmt(b.i_trip_A) + " A)");
  const double i_fs = b.current_full_scale_A();
  if (b.i_trip_A >= i_fs) l.fail("i_trip_A", "must be below the measurable range " + fmt(i_fs) + " A");
  const Table pr = doc.table("protection");
  b.hardware_overcurrent = pr.boolean("hardware_overcurrent");
  b.run_without_hardware_overcurrent = pr.boolean("run_without_hardware_overcurrent");
  b.speed_max_rpm = pr.number("speed_max_rpm");
  b.overspeed_rpm = pr.number("overspeed_rpm");
  b.safe_state_active_short = pr.text("safe_state") == "active_short";
  b.regen_limit_start_V = pr.number("regen_limit_start_V");
  b.regen_limit_full_V = pr.number("regen_limit_full_V");
  if (!(b.regen_limit_start_V > b.v_bus_nominal_V)) {
    pr.fail("regen_limit_start_V", "must be above limits.v_bus_nominal_V (" + fmt(b.v_bus_nominal_V) + " V)");
  }
  if (!(b.regen_limit_full_V > b.regen_limit_start_V && b.regen_limit_full_V < b.v_bus_max_V)) {
    pr.fail("regen_limit_full_V", "must satisfy regen_limit_start_V < full < limits.v_bus_max_V (" + fmt(b.v_bus_max_V) + " V)");
  }
  if (!(b.overspeed_rpm > b.speed_max_rpm)) pr.fail("overspeed_rpm", "must be above speed_max_rpm (" + fmt(b.speed_max_rpm) + " rpm)");
  return b;
}

}  // namespace hinf::config
