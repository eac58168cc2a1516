// Plant validation: the switching emulator against analytic solutions.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "hal_host/registers.h"
#include "sim_test_util.h"

namespace hinf::sim {
namespace {

using test::base_config;
using test::compare_for_duty;

void set_compare(std::uint16_t a, std::uint16_t b, std::uint16_t c) {
  auto& r = hal::host::regs();
  r.ccr_preload = {a, b, c};
  r.moe = true;
}

// Locked rotor, constant duty, no dead time: the current sampled at the counter peak follows the
// analytic first-order RL step i(t) = V/R (1 - exp(-t R/L)) of the period-averaged voltage.
TEST(SimValidation, LockedRotorStepMatchesAnalyticRL) {
  EmulatorConfig cfg = base_config();
  cfg.board.update_at_peak = false;  // the step starts at the first valley (t = 0): the analytic reference
  cfg.mech = EmulatorConfig::Mech::locked;
  cfg.dead_time_enabled = false;
  cfg.theta0_rad = 0.7;
  Emulator emu(cfg);
  const std::uint16_t arr = emu.arr();
  const std::uint16_t ca = compare_for_duty(0.545, arr), cb = compare_for_duty(0.4775, arr);
  const double vdc = 48.0;
  const double va = (2.0 * ca - 2.0 * cb) / 3.0 / arr * vdc;  // exact average phase-a voltage
  const double R = cfg.motor.R_ohm, L = cfg.motor.L_H;
  double max_err = 0, last_i = 0;
  int adc_mismatch = 0;
  const Board& b = cfg.board;
  emu.isr = [&]() {
    const double t = emu.t_sample_s();
    const double i = emu.i_abc_at_sample_A()[0];
    const double ref = va / R * (1.0 - std::exp(-t * R / L));
    max_err = std::max(max_err, std::fabs(i - ref));
    last_i = i;
    // the ADC result is the sampled current through the board's scaling, quantised
    const double v = b.amp_offset_V + b.amp_gain * b.shunt_ohm * i;
    const auto expect = static_cast<std::uint16_t>(std::nearbyint(v / b.adc_vref_V * b.adc_full_scale()));
    if (hal::host::regs().jdr.i_a_counts != expect) ++adc_mismatch;
  };
  set_compare(ca, cb, cb);
  emu.run_for(8e-3);  // ~10 L/R
  // Tolerance 0.2 mA (0.04 % of the 0.5 A final value): the sample at the peak equals the
  // period-averaged current only up to the ripple's curvature, of order ripple * (R/L) * Ts / 4
  // = 0.03 A * 0.06 / 4 = 0.5 mA worst case, about 0.1 mA for these duties.
  EXPECT_LT(max_err, 2e-4) << "max |i_sampled - i_RL| = " << max_err;
  EXPECT_NEAR(last_i, va / R, 2e-4);
  EXPECT_EQ(adc_mismatch, 0);
  RecordProperty("max_err_A", std::to_string(max_err));
  std::printf("locked-rotor RL step: max error %.3g A of %.3g A\n", max_err, va / R);
}

// The printed Table 1 inductance (359 mH, L/R = 83 ms): the exponential step is exact for any L.
TEST(SimValidation, LockedRotorStepWithThePrinted359mHMotor) {
  EmulatorConfig cfg = base_config();
  cfg.board.update_at_peak = false;  // the step starts at the first valley (t = 0): the analytic reference
  const Motor m = load_motor(test::source_path("config/motors/table1_L359m.toml"));
  cfg.motor = PlantParams{m.R_ohm, m.L_H, m.phi_Wb, m.J_kgm2, m.F_Nms, m.KT_NmPerA, m.pole_pairs};
  cfg.mech = EmulatorConfig::Mech::locked;
  cfg.dead_time_enabled = false;
  Emulator emu(cfg);
  const std::uint16_t arr = emu.arr();
  const std::uint16_t ca = compare_for_duty(0.6, arr), cb = compare_for_duty(0.45, arr);
  const double va = (2.0 * ca - 2.0 * cb) / 3.0 / arr * 48.0;
  const double R = m.R_ohm, L = m.L_H;
  double max_err = 0;
  emu.isr = [&]() {
    const double ref = va / R * (1.0 - std::exp(-emu.t_sample_s() * R / L));
    max_err = std::max(max_err, std::fabs(emu.i_abc_at_sample_A()[0] - ref));
  };
  set_compare(ca, cb, cb);
  emu.run_for(test::short_mode() ? 0.05 : 0.2);
  // Tolerance 2 uA: with L = 359 mH the ripple is 100x smaller than with 3.59 mH (0.3 mA), so
  // the peak sample deviates from the averaged RL solution by far less than the 3.59 mH case.
  EXPECT_LT(max_err, 2e-6);
  std::printf("locked-rotor RL step, L = 359 mH: max error %.3g A\n", max_err);
}

// Constant driven speed, switches off, currents zero: the floating terminal voltages are the
// back-EMF, |e| = phi * omega_e (amplitude invariant), averaged over one period.
TEST(SimValidation, OpenCircuitBackEmfEqualsPhiOmega) {
  EmulatorConfig cfg = base_config();
  cfg.mech = EmulatorConfig::Mech::driven;
  const double w = 150.0;
  cfg.drive_omega_rad_s = w;
  Emulator emu(cfg);
  hal::host::regs().moe = false;
  double max_rel = 0;
  for (int k = 0; k < 400; ++k) {
    emu.step_period();
    const double e = std::hypot(emu.v_alpha_avg_V(), emu.v_beta_avg_V());
    max_rel = std::max(max_rel, std::fabs(e / (cfg.motor.phi_Wb * w) - 1.0));
    ASSERT_EQ(emu.state().i_alpha_A, 0.0);
    ASSERT_EQ(emu.state().i_beta_A, 0.0);
  }
  // Tolerance 1e-4: a floating leg voltage is held from the start of each inter-event interval
  // (<= 25 us), so the period average of the rotating EMF is off by about (omega h)^2/24 < 1e-6;
  // plus the period averaging itself (sinc of 7.5 mrad, 2e-6).
  EXPECT_LT(max_rel, 1e-4);
  std::printf("open-circuit back-EMF: max relative error %.3g\n", max_rel);
}

// Constant driven speed, all low-side switches on (short circuit): steady current
// I = -j omega phi / (R + j omega L) in the rotor frame: magnitude and angle.
TEST(SimValidation, ShortCircuitCurrentMatchesBackEmfPhasor) {
  EmulatorConfig cfg = base_config();
  cfg.mech = EmulatorConfig::Mech::driven;
  const double w = 150.0;
  cfg.drive_omega_rad_s = w;
  Emulator emu(cfg);
  set_compare(0, 0, 0);
  emu.run_for(20e-3);  // 24 L/R: transient gone to 4e-11
  const double R = cfg.motor.R_ohm, L = cfg.motor.L_H, phi = cfg.motor.phi_Wb;
  const double den = R * R + w * w * L * L;
  const double id_ref = -(w * phi) * (w * L) / den, iq_ref = -(w * phi) * R / den;
  double max_err = 0;
  for (int k = 0; k < 200; ++k) {
    emu.step_period();
    const double th = emu.theta_e_rad();
    const auto& x = emu.state();
    const double id = x.i_alpha_A * std::cos(th) + x.i_beta_A * std::sin(th);
    const double iq = -x.i_alpha_A * std::sin(th) + x.i_beta_A * std::cos(th);
    max_err = std::max({max_err, std::fabs(id - id_ref), std::fabs(iq - iq_ref)});
  }
  // Tolerance 1e-7 A: the electrical step is exact at constant speed; only the truncated series
  // (< 1e-10 per step) and round-off remain.
  EXPECT_LT(max_err, 1e-7) << "id_ref " << id_ref << " iq_ref " << iq_ref;
  std::printf("short-circuit current: max error %.3g A (|I| = %.4g A)\n", max_err, std::hypot(id_ref, iq_ref));
}

// Above the speed where the line-to-line EMF exceeds the bus, the diodes rectify with the
// switches off: current flows, the torque brakes, energy returns to the bus.
TEST(SimValidation, DiodeRectificationAboveBusVoltage) {
  EmulatorConfig cfg = base_config();
  cfg.mech = EmulatorConfig::Mech::driven;
  cfg.drive_omega_rad_s = 1500.0;  // sqrt(3) * 1500 * 0.0245 = 63.7 V > 48 V
  cfg.i_trip_A = -1;               // no break: we want to see the diode currents
  Emulator emu(cfg);
  hal::host::regs().moe = false;
  double torque_sum = 0;
  const int n = 400;
  emu.run_for(10e-3);
  for (int k = 0; k < n; ++k) {
    emu.step_period();
    torque_sum += emu.torque_Nm();
  }
  EXPECT_GT(emu.peak_abs_phase_current_A(), 0.1);
  EXPECT_LT(torque_sum / n, 0.0);
  EXPECT_LT(emu.state().e_in_J, 0.0);  // power flows into the bus
  // Below that speed nothing flows.
  EmulatorConfig slow = cfg;
  slow.drive_omega_rad_s = 1000.0;  // 42.4 V < 48 V
  Emulator emu2(slow);
  hal::host::regs().moe = false;
  emu2.run_for(10e-3);
  EXPECT_EQ(emu2.peak_abs_phase_current_A(), 0.0);
}

// Switching model vs averaged model over a period, with dead time: pole voltage
// u_x = d_x Vdc - sign(i_x) (Td/Ts) Vdc; steady locked-rotor current I = V/R.
TEST(SimValidation, SwitchingMatchesAveragedModelWithDeadTimeError) {
  EmulatorConfig cfg = base_config();
  cfg.mech = EmulatorConfig::Mech::locked;
  cfg.theta0_rad = 0.0;
  Emulator emu(cfg);
  const std::uint16_t arr = emu.arr();
  const std::uint16_t ca = compare_for_duty(0.56, arr), cb = compare_for_duty(0.47, arr);
  const double vdc = 48.0, R = cfg.motor.R_ohm;
  set_compare(ca, cb, cb);
  emu.run_for(15e-3);
  double i_meas = 0;
  const int n = 20;
  for (int k = 0; k < n; ++k) {
    emu.step_period();
    i_meas += emu.i_abc_at_sample_A()[0] / n;
  }
  const double td_ts = std::round(cfg.board.dead_time_ticks()) / (2.0 * arr);
  // i_a > 0, i_b = i_c < 0
  const double ua = ca / double(arr) * vdc - td_ts * vdc, ub = cb / double(arr) * vdc + td_ts * vdc;
  const double i_avg_model = (2 * ua - 2 * ub) / 3 / R;
  const double i_no_dt = (2.0 * ca - 2.0 * cb) / 3 / arr * vdc / R;
  // Tolerance 1 mA (0.3 %): the averaged model ignores the ripple's curvature (< 0.5 mA) and the
  // short intervals in which the voltage is set by the diodes are exactly Td long only while
  // the current keeps its sign, as here. The dead-time term itself is 220 mA, so a model
  // without it fails by far.
  EXPECT_NEAR(i_meas, i_avg_model, 1e-3);
  EXPECT_GT(std::fabs(i_meas - i_no_dt), 0.1);
  std::printf("switching vs averaged: %.5f A vs %.5f A (without the dead-time term %.5f A)\n", i_meas, i_avg_model, i_no_dt);
}

// Energy balance over a closed-loop run with load and friction:
// electrical input = copper loss + change of magnetic energy + friction + load work + change of
// kinetic energy.
TEST(SimValidation, EnergyBalanceOverARun) {
  EmulatorConfig cfg = base_config();
  cfg.theta0_rad = 0.3;
  Emulator emu(cfg);
  const std::uint16_t arr = emu.arr();
  // test controller: q-axis voltage of 6 V along the encoder angle, one period advance
  emu.isr = [&]() {
    const double th = emu.theta_e_rad() + emu.state().omega_rad_s * emu.Ts_s() + M_PI / 2;
    const double v = 6.0, vdc = 48.0;
    double vx[3];
    for (int k = 0; k < 3; ++k) vx[k] = v * std::cos(th - 2 * M_PI * k / 3);
    const double mid = 0.5 * (std::max({vx[0], vx[1], vx[2]}) + std::min({vx[0], vx[1], vx[2]}));
    std::uint16_t c[3];
    for (int k = 0; k < 3; ++k) c[k] = compare_for_duty(0.5 + (vx[k] - mid) / vdc, arr);
    hal::host::regs().ccr_preload = {c[0], c[1], c[2]};
  };
  emu.inputs = [](double t) {
    PeriodInputs in;
    in.load_Nm = 5e-3 * std::sin(2 * M_PI * 5 * t) + 2e-3;
    return in;
  };
  hal::host::regs().moe = true;
  const double e0 = emu.magnetic_energy_J() + emu.kinetic_energy_J();
  emu.run_for(test::short_mode() ? 0.1 : 0.4);
  const PlantState& x = emu.state();
  const double out = x.e_cu_J + x.e_fric_J + x.e_load_J + emu.magnetic_energy_J() + emu.kinetic_energy_J() - e0;
  const double rel = std::fabs(x.e_in_J - out) / x.e_in_J;
  // Tolerance 1e-3: the energy integrals use the current as linear within each inter-edge
  // interval (error ~ (R h / L)^2 ~ 1e-3 of the ripple's share) and the mechanics a second-order
  // step; a missing or wrong term (e.g. dead-time diodes, EMF sign) gives errors of percent.
  EXPECT_LT(rel, 1e-3) << "in " << x.e_in_J << " J, out " << out << " J";
  EXPECT_GT(emu.state().omega_rad_s, 50.0);  // the motor really ran
  EXPECT_GT(x.e_cu_J, 0.0);
  std::printf("energy balance: in %.6g J, accounted %.6g J, relative error %.3g\n", x.e_in_J, out, rel);
}

}  // namespace
}  // namespace hinf::sim
