// Timing contract of the emulated peripherals: ADC at the counter peak, preload at the update
// event (one-period delay), shunt model, break, non-finite state, reproducible noise.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "hal/hal.h"
#include "hal_host/registers.h"
#include "sim_test_util.h"

namespace hinf::sim {
namespace {

using test::base_config;
using test::compare_for_duty;

class SimTimingPwm : public ::testing::TestWithParam<double> {};

TEST_P(SimTimingPwm, AdcSamplesAtCounterPeakAndIsrAfterConversion) {
  EmulatorConfig cfg = base_config();
  cfg.f_pwm_Hz = GetParam();
  Emulator emu(cfg);
  EXPECT_EQ(hal::pwm_arr_ticks(), static_cast<std::uint16_t>(std::lround(cfg.board.f_timer_Hz / (2 * GetParam()))));
  EXPECT_NEAR(emu.Ts_s(), 1.0 / GetParam(), 1e-15);
  std::vector<double> ts, ti;
  emu.isr = [&]() {
    ts.push_back(emu.t_sample_s());
    ti.push_back(emu.t_isr_s());
  };
  emu.run_for(20 * emu.Ts_s());
  ASSERT_EQ(ts.size(), 20U);
  const double conv = std::round(cfg.board.conversion_delay_ticks()) / cfg.board.f_timer_Hz;
  for (std::size_t k = 0; k < ts.size(); ++k) {
    // counter peak = middle of the period (tolerance: double round-off of tick arithmetic)
    EXPECT_NEAR(ts[k], (k + 0.5) * emu.Ts_s(), 1e-12);
    EXPECT_NEAR(ti[k] - ts[k], conv, 1e-12);
  }
}
INSTANTIATE_TEST_SUITE_P(PwmFrequencies, SimTimingPwm, ::testing::Values(20e3, 10e3, 40e3));

// Valley update (RCR = 0): a compare value written by the ISR in period k takes effect at the
// update event that starts period k + 1: the period-averaged voltage changes one period later.
TEST(SimTiming, CompareWrittenInPeriodKAppliesInPeriodKPlus1) {
  EmulatorConfig cfg = base_config();
  cfg.board.update_at_peak = false;  // timer.update_event = "valley" (RCR = 0): the whole period uses one value
  cfg.dead_time_enabled = false;
  cfg.mech = EmulatorConfig::Mech::locked;
  Emulator emu(cfg);
  const std::uint16_t arr = emu.arr();
  const std::uint16_t c_hi = compare_for_duty(0.6, arr), c_mid = compare_for_duty(0.5, arr);
  std::uint64_t isr_period = 0;
  emu.isr = [&]() {
    isr_period = emu.period_index();
    if (isr_period == 10) hal::pwm_write_compare({c_hi, c_mid, c_mid});
  };
  hal::pwm_write_compare({c_mid, c_mid, c_mid});
  ASSERT_TRUE(hal::gates_enable());
  std::vector<double> va;
  for (int k = 0; k < 14; ++k) {
    emu.step_period();
    va.push_back(emu.v_alpha_avg_V());
  }
  const double v_new = 2.0 * (c_hi - c_mid) / 3.0 / arr * 48.0;
  for (int k = 0; k <= 10; ++k) EXPECT_NEAR(va[static_cast<std::size_t>(k)], 0.0, 1e-9) << "period " << k;
  for (int k = 11; k < 14; ++k) EXPECT_NEAR(va[static_cast<std::size_t>(k)], v_new, 1e-9) << "period " << k;
}

// Peak update (timer.update_event = "peak", RCR = 1, the shipped boards): a value written by the
// ISR of period k (after the peak-triggered sample k) is transferred at the peak of period k + 1:
// period k + 1 (valley to valley) has the old value in its up-count half and the new one in its
// down-count half (half the step), period k + 2 the new one throughout. So the voltage computed
// from sample k acts exactly from sample k + 1 to sample k + 2 (the laws' one-period delay).
TEST(SimTiming, PeakUpdateAppliesFromTheNextSampleToTheOneAfter) {
  EmulatorConfig cfg = base_config();
  cfg.board.update_at_peak = true;
  cfg.dead_time_enabled = false;
  cfg.mech = EmulatorConfig::Mech::locked;
  Emulator emu(cfg);
  const std::uint16_t arr = emu.arr();
  const std::uint16_t c_hi = compare_for_duty(0.6, arr), c_mid = compare_for_duty(0.5, arr);
  emu.isr = [&]() {
    if (emu.period_index() == 10) hal::pwm_write_compare({c_hi, c_mid, c_mid});
  };
  hal::pwm_write_compare({c_mid, c_mid, c_mid});
  ASSERT_TRUE(hal::gates_enable());
  std::vector<double> va;
  for (int k = 0; k < 14; ++k) {
    emu.step_period();
    va.push_back(emu.v_alpha_avg_V());
  }
  const double v_new = 2.0 * (c_hi - c_mid) / 3.0 / arr * 48.0;
  for (int k = 1; k <= 10; ++k) EXPECT_NEAR(va[static_cast<std::size_t>(k)], 0.0, 1e-9) << "period " << k;
  EXPECT_NEAR(va[11], 0.5 * v_new, 1e-9) << "period 11: old value up to the peak, new one after";
  for (int k = 12; k < 14; ++k) EXPECT_NEAR(va[static_cast<std::size_t>(k)], v_new, 1e-9) << "period " << k;
}

// gates_disable() from the ISR acts at the ISR instant (not at the next update event): the rest
// of that period the bridge conducts through its diodes only (the voltage reverses), and the
// current decays to exactly zero.
TEST(SimTiming, GatesDisabledInTheIsrActAtOnce) {
  EmulatorConfig cfg = base_config();
  cfg.mech = EmulatorConfig::Mech::locked;
  Emulator emu(cfg);
  const std::uint16_t arr = emu.arr();
  hal::pwm_write_compare({compare_for_duty(0.6, arr), compare_for_duty(0.45, arr), compare_for_duty(0.45, arr)});
  ASSERT_TRUE(hal::gates_enable());
  emu.isr = [&]() {
    if (emu.period_index() == 100) hal::gates_disable();
  };
  std::vector<double> va;
  for (int k = 0; k < 102; ++k) {
    emu.step_period();
    va.push_back(emu.v_alpha_avg_V());
  }
  EXPECT_FALSE(hal::gates_enabled());
  // period 99: normal PWM; period 100: on until ARR + conversion delay, then diodes (v_alpha of
  // about -2/3 Vdc against the positive i_a); period 101: diodes or floating
  EXPECT_GT(va[99], 1.0);
  EXPECT_LT(va[100], va[99] - 5.0);
  EXPECT_GT(va[100], -32.0);
  emu.run_for(5e-3);
  EXPECT_EQ(emu.i_abc_A()[0], 0.0);
}

// Low-side shunts: a leg whose high side conducts at the sampling instant reads zero current.
TEST(SimTiming, ShuntReadsOnlyWhileLowSideConducts) {
  EmulatorConfig cfg = base_config();
  cfg.mech = EmulatorConfig::Mech::locked;
  Emulator emu(cfg);
  const std::uint16_t arr = emu.arr();
  hal::pwm_write_compare({arr, compare_for_duty(0.95, arr), compare_for_duty(0.95, arr)});
  ASSERT_TRUE(hal::gates_enable());
  emu.run_for(5e-3);
  const auto i = emu.i_abc_at_sample_A();
  ASSERT_GT(i[0], 0.2);
  const Board& b = cfg.board;
  const auto zero = static_cast<std::uint16_t>(std::nearbyint(b.amp_offset_V / b.adc_vref_V * b.adc_full_scale()));
  EXPECT_EQ(hal::adc_read_injected().i_a_counts, zero);  // high side on: shunt carries nothing
  EXPECT_NE(hal::adc_read_injected().i_b_counts, zero);  // low side on: shunt carries i_b
}

// Overcurrent -> break: all switches off at once, latched; the current then decays through the
// diodes and conduction ends at the zero crossing (no chatter: it stays exactly zero).
TEST(SimTiming, BreakForcesSwitchesOffAndDiodesEndAtZeroCrossing) {
  EmulatorConfig cfg = base_config();
  cfg.mech = EmulatorConfig::Mech::locked;
  Emulator emu(cfg);
  const std::uint16_t arr = emu.arr();
  hal::pwm_write_compare({compare_for_duty(0.75, arr), compare_for_duty(0.25, arr), compare_for_duty(0.5, arr)});
  ASSERT_TRUE(hal::gates_enable());
  emu.run_for(3e-3);
  ASSERT_TRUE(emu.break_event());
  EXPECT_TRUE(hal::break_latched());
  EXPECT_FALSE(hal::gates_enabled());
  EXPECT_FALSE(hal::gates_enable());  // refused while latched
  // the trip is located inside the interval: the peak current exceeds the threshold by at most
  // the error of linear interpolation over one interval (tolerance 1 %)
  EXPECT_LT(emu.peak_abs_phase_current_A(), cfg.board.i_trip_A * 1.01);
  EXPECT_GT(emu.peak_abs_phase_current_A(), cfg.board.i_trip_A * 0.999);
  emu.run_for(5e-3);
  const auto i = emu.i_abc_A();
  EXPECT_EQ(i[0], 0.0);
  EXPECT_EQ(i[1], 0.0);
  EXPECT_EQ(i[2], 0.0);
  hal::break_clear();
  EXPECT_TRUE(hal::gates_enable());
}

// Input dead zone (Fig. 6) on the phase part of the pole voltages: |u| <= dz -> 0, else |u| - dz.
TEST(SimTiming, InputDeadZoneReducesThePhaseVoltages) {
  EmulatorConfig cfg = base_config();
  cfg.board.update_at_peak = false;  // timer.update_event = "valley" (RCR = 0): the whole period uses one value
  cfg.dead_time_enabled = false;
  cfg.mech = EmulatorConfig::Mech::locked;
  cfg.dead_zone_V = 0.25;
  Emulator emu(cfg);
  const std::uint16_t arr = emu.arr();
  // phase voltages +1.0, -0.5, -0.5 V (duty offsets 1/48 and -0.5/48 around 1/2)
  const double ca = (0.5 + 1.0 / 48.0) * arr, cb = (0.5 - 0.5 / 48.0) * arr;
  hal::pwm_write_compare({static_cast<std::uint16_t>(std::lround(ca)), static_cast<std::uint16_t>(std::lround(cb)),
                          static_cast<std::uint16_t>(std::lround(cb))});
  ASSERT_TRUE(hal::gates_enable());
  emu.step_period();
  const double ua = (std::lround(ca) - 0.5 * arr) / arr * 48.0, ub = (std::lround(cb) - 0.5 * arr) / arr * 48.0;
  const double u0 = (ua + 2 * ub) / 3;
  auto dz = [](double x) { return x > 0.25 ? x - 0.25 : x < -0.25 ? x + 0.25 : 0.0; };
  const double va = (2 * dz(ua - u0) - 2 * dz(ub - u0)) / 3;
  EXPECT_NEAR(emu.v_alpha_avg_V(), va, 1e-9);
  EXPECT_LT(emu.v_alpha_avg_V(), 0.7);  // 1.0 V without the dead zone
}

// Backlash of width 2 dz: the output follows the input only after the input has moved by dz.
TEST(SimTiming, InputBacklashHoldsUntilTheInputMovesByTheGap) {
  EmulatorConfig cfg = base_config();
  cfg.board.update_at_peak = false;  // timer.update_event = "valley" (RCR = 0): the whole period uses one value
  cfg.dead_time_enabled = false;
  cfg.mech = EmulatorConfig::Mech::locked;
  cfg.dead_zone_V = 0.25;
  cfg.dead_zone_kind = DeadZoneKind::backlash;
  Emulator emu(cfg);
  const std::uint16_t arr = emu.arr();
  auto cmp = [&](double va) {  // phase voltages va, -va/2, -va/2
    return hal::PwmCompare{static_cast<std::uint16_t>(std::lround((0.5 + va / 48.0) * arr)),
                           static_cast<std::uint16_t>(std::lround((0.5 - 0.5 * va / 48.0) * arr)),
                           static_cast<std::uint16_t>(std::lround((0.5 - 0.5 * va / 48.0) * arr))};
  };
  ASSERT_TRUE(hal::gates_enable());
  std::vector<double> out;
  for (double va : {1.0, 0.9, 0.7, 1.0, 0.3}) {
    hal::pwm_write_compare(cmp(va));
    emu.step_period();
    out.push_back(emu.v_alpha_avg_V());
  }
  // phase a: input 1.0 -> output 0.75; 0.9, 0.7, 1.0 stay inside [0.5, 1.0]: held; 0.3 -> 0.55.
  // phases b, c: -0.5 -> -0.25, then held (inside [-0.5, 0]). v_alpha = (2 y_a - 2 y_b) / 3.
  // Tolerance 20 mV: the compare values are whole ticks (48 V / 4250 = 11 mV of pole voltage).
  const double held = (2 * 0.75 + 2 * 0.25) / 3, last = (2 * 0.55 + 2 * 0.25) / 3;
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(out[static_cast<std::size_t>(k)], held, 0.02) << k;
  EXPECT_NEAR(out[4], last, 0.02);
}

// Bus with source resistance and capacitor: in steady state it sags by R_source * <i_dc>, with
// <i_dc> = sum over legs of (high-side conduction fraction) * i_x.
TEST(SimTiming, RcBusSagsByTheSourceResistanceDrop) {
  EmulatorConfig cfg = base_config();
  cfg.mech = EmulatorConfig::Mech::locked;
  cfg.bus = BusModel::rc;
  cfg.r_source_ohm = 5.0;
  cfg.c_bus_F = 1e-3;
  Emulator emu(cfg);
  const std::uint16_t arr = emu.arr();
  const std::uint16_t ca = compare_for_duty(0.6, arr), cb = compare_for_duty(0.45, arr);
  hal::pwm_write_compare({ca, cb, cb});
  ASSERT_TRUE(hal::gates_enable());
  emu.run_for(0.06);  // 12 R C
  double v_mean = 0, idc = 0;
  const int n = 40;
  const double td_ts = std::round(cfg.board.dead_time_ticks()) / (2.0 * arr);
  const double d[3] = {ca / double(arr), cb / double(arr), cb / double(arr)};
  for (int k = 0; k < n; ++k) {
    emu.step_period();
    v_mean += emu.state().v_bus_V / n;
    const auto i = emu.i_abc_at_sample_A();
    for (int j = 0; j < 3; ++j) idc += (d[j] - (i[j] > 0 ? td_ts : -td_ts)) * i[j] / n;
  }
  const double sag = 48.0 - v_mean;
  ASSERT_GT(sag, 0.3);
  // Tolerance 3 % of the sag: the capacitor ripple and the sampled (not averaged) currents
  EXPECT_NEAR(sag, cfg.r_source_ohm * idc, 0.03 * sag) << "sag " << sag << " V, R <i_dc> " << cfg.r_source_ohm * idc;
}

// The inverter record (Emulator::ActionInterval, `hil run --inverter-record`): with DC phase
// currents far from zero every leg's average differs from the ideal bridge's by exactly one dead
// time per period: -Vdc Td / (2 ARR) for a current into the motor (the low diode conducts in both
// dead times: the high pulse is Td short), +Vdc Td / (2 ARR) out of it; the edge currents lie
// about the interval's middle by the PWM ripple; and recording changes nothing in the trajectory.
TEST(SimTiming, InverterRecordShowsTheDeadTimeVoltsPerLeg) {
  EmulatorConfig cfg = base_config();
  cfg.mech = EmulatorConfig::Mech::locked;
  Emulator plain(cfg);
  Emulator emu(cfg);  // (the second constructor resets the registers both share: write them after it)
  emu.enable_interval_record(true);
  const std::uint16_t arr = emu.arr();
  const std::uint16_t ca = compare_for_duty(0.6, arr), cb = compare_for_duty(0.45, arr);
  for (Emulator* e : {&plain, &emu}) {
    hal::pwm_write_compare({ca, cb, cb});
    ASSERT_TRUE(hal::gates_enable());
    e->run_for(0.02);  // 20 L / R: the currents are at their DC values
  }
  ASSERT_GT(emu.interval_records(), 300U);
  const Emulator::ActionInterval& r = emu.last_interval();
  ASSERT_TRUE(r.gates_on);
  const double vdt = r.v_bus_V * std::round(cfg.board.dead_time_ticks()) / (2.0 * arr);
  const double sign[3] = {1, -1, -1};  // i_a ~ +0.74 A, i_b = i_c ~ -0.37 A
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(r.compare[k], k == 0 ? ca : cb);
    ASSERT_GT(sign[k] * r.i_mid_A[k], 0.3) << "leg " << k;
    // tolerance 1e-9 V: the interval average is exact (piecewise constant leg voltages)
    EXPECT_NEAR(r.v_leg_avg_V[k] - r.v_bus_V * r.compare[k] / arr, -sign[k] * vdt, 1e-9) << "leg " << k;
    // the edges lie symmetric about the middle to within the current's change over a period
    // (the fundamental is DC here: only the ripple, < 20 mA at these duties)
    EXPECT_NEAR(r.i_off_high_A[k] + r.i_off_low_A[k], 2 * r.i_mid_A[k], 1e-4) << "leg " << k;
    EXPECT_LT(std::fabs(r.i_off_high_A[k] - r.i_mid_A[k]), 0.02) << "leg " << k;
  }
  EXPECT_EQ(emu.state().i_alpha_A, plain.state().i_alpha_A);
  EXPECT_EQ(emu.state().i_beta_A, plain.state().i_beta_A);
}

TEST(SimTiming, NonFiniteStateStopsWithTimeAndState) {
  EmulatorConfig cfg = base_config();
  Emulator emu(cfg);
  emu.inputs = [](double t) {
    PeriodInputs in;
    in.load_Nm = t > 1e-3 ? std::nan("") : 0.0;
    return in;
  };
  try {
    emu.run_for(5e-3);
    FAIL() << "no error";
  } catch (const SimError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("non-finite"), std::string::npos) << m;
    EXPECT_NE(m.find("t = 0.00"), std::string::npos) << m;
    EXPECT_NE(m.find("omega_rad_s"), std::string::npos) << m;
  }
}

std::vector<std::uint16_t> noisy_samples(std::uint64_t seed) {
  EmulatorConfig cfg = base_config();
  cfg.adc_noise_A_rms = 0.02;
  cfg.seed = seed;
  Emulator emu(cfg);
  std::vector<std::uint16_t> s;
  emu.isr = [&]() { s.push_back(hal::adc_read_injected().i_a_counts); };
  emu.run_for(200 * emu.Ts_s());
  return s;
}

TEST(SimTiming, AdcNoiseIsSeededAndHasTheRequestedLevel) {
  const auto a = noisy_samples(7), b = noisy_samples(7), c = noisy_samples(8);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  double m = 0, v = 0;
  for (auto x : a) m += x;
  m /= a.size();
  for (auto x : a) v += (x - m) * (x - m);
  const Board bd = test::default_board();
  const double sd_A = std::sqrt(v / (a.size() - 1)) * bd.adc_vref_V / bd.adc_full_scale() / (bd.amp_gain * bd.shunt_ohm);
  // 200 samples: the standard deviation estimate is within +-20 % with > 99 % probability
  // (quantisation adds 0.8 mA rms, negligible against 20 mA)
  EXPECT_NEAR(sd_A, 0.02, 0.004);
}

}  // namespace
}  // namespace hinf::sim
