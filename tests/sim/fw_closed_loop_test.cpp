// Closed loop through the runner (as `hil run`) with the REAL firmware application
// (firmware/app, fixed point, hinf_fw_app) linked in: PI law, encoder angle (`true` source).
// Shorter runs under sanitizers (HINF_SIM_SHORT), same assertions.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <cstdlib>
#include <string>

#include "hal/hal.h"
#include "sim/runner.h"
#include "app_run_util.h"
#include "trace_csv.h"

namespace hinf::sim {
namespace {

using test::kApp;
using test::scenario;
using test::short_mode;

// A speed step to 1000 rpm without load or perturbation. The firmware follows it as a jerk-
// limited move (1000 rad/s^2, 1e5 rad/s^3) from RUN at 0.3 s; it is complete by 0.42 s, so the
// error after the 0.5 s settle time is the loop's own tracking error.
TEST(FwClosedLoop, SpeedStepIsTrackedWithTheFirmwarePiLaw) {
  Scenario sc = load_scenario(scenario("fig4_hinf_nominal.toml"));
  sc.ref_profile = RefProfile::constant;
  sc.ref_unit = SpeedUnit::rpm;
  sc.ref_value = 1000.0;
  sc.ref_scale = 1.0;
  sc.loads.clear();
  sc.perturbation = Perturbation::none;
  RunOptions o;
  o.design = "pi";
  o.angle = "true";
  o.plot = false;
  o.duration_s = 1.0;
  const Metrics m = run_scenario(sc, o, kApp);
  EXPECT_TRUE(m.faults.empty()) << (m.faults.empty() ? std::string() : m.faults[0].kind + " at t = " + std::to_string(m.faults[0].t_s));
  EXPECT_EQ(m.controller.rfind("hinf-fw pi", 0), 0U) << m.controller;
  // measured 0.33 rpm (ripple of the 20 kHz PWM and dead time through the speed PI); 2 rpm
  // would still catch a wrong scaling or sign (errors of tens to hundreds of rpm)
  EXPECT_LT(m.max_speed_err_rpm, 2.0);
  EXPECT_LT(m.max_abs_id_A, 0.05);  // id held at 0 by the d current loop (measured 0.018 A)
  // the encoder is read in the ISR; the runner takes the true angle after the ISR returns: at
  // 105 rad/s each 10 us of emulated ISR latency is 1e-3 rad
  EXPECT_LT(m.max_abs_angle_err_rad, 5e-3);
  EXPECT_LT(std::fabs(m.energy_balance_rel_err), 1e-3);
}

// trace.csv's firmware columns come from the drive's PeriodRecord (through the probes): at a
// steady 1000 rpm (no load) the firmware's speed omega_hat_rpm is the plant's, its commanded
// |v_dq| is the applied period-averaged |v_alpha,beta|, and the voltage limit is not active.
TEST(FwClosedLoop, TraceCarriesTheFirmwaresSpeedAndVoltages) {
  Scenario sc = load_scenario(scenario("fig4_hinf_nominal.toml"));
  sc.ref_profile = RefProfile::constant;
  sc.ref_unit = SpeedUnit::rpm;
  sc.ref_value = 1000.0;
  sc.ref_scale = 1.0;
  sc.loads.clear();
  sc.perturbation = Perturbation::none;
  RunOptions o;
  o.design = "pi";
  o.angle = "true";
  o.plot = false;
  o.duration_s = 0.8;
  o.decimation = 1;
  o.out_dir = (std::filesystem::temp_directory_path() / "hinf_fw_trace_probes").string();
  const Metrics m = run_scenario(sc, o, kApp);
  ASSERT_TRUE(m.faults.empty()) << m.faults[0].kind;
  const test::TraceCsv tr(o.out_dir + "/trace.csv");
  const std::size_t t = tr.column("t_s"), w = tr.column("omega_rpm"), w_hat = tr.column("omega_hat_rpm"),
                    vd = tr.column("v_d_V"), vq = tr.column("v_q_V"), va = tr.column("v_alpha_V"),
                    vb = tr.column("v_beta_V"), lim = tr.column("v_limited");
  double max_w_diff = 0, sum_vdq = 0, sum_vab = 0, n_limited = 0;
  std::size_t n = 0;
  for (std::size_t k = 0; k < tr.rows(); ++k) {
    if (tr.at(k, t) < 0.5) continue;
    ++n;
    max_w_diff = std::max(max_w_diff, std::fabs(tr.at(k, w_hat) - tr.at(k, w)));
    sum_vdq += std::hypot(tr.at(k, vd), tr.at(k, vq));
    sum_vab += std::hypot(tr.at(k, va), tr.at(k, vb));
    n_limited += tr.at(k, lim);
  }
  ASSERT_GT(n, 5000U);
  // measured 0.041 rpm (the encoder speed; the round-robin channel is at most 5 periods old at a
  // steady speed); an electrical-for-mechanical or unit mix-up would be hundreds of rpm
  EXPECT_LT(max_w_diff, 0.5);
  // measured 4.499 V vs 4.492 V (the dead-time compensation's share); a wrong voltage base or
  // unit would be off by far more than 2 %
  EXPECT_NEAR(sum_vdq / n, sum_vab / n, 0.02 * sum_vab / n);
  EXPECT_EQ(n_limited, 0);
}

// The paper's Fig. 4 conditions (reference (31) in rpm, load (32), perturbation (33)) with the
// firmware PI law and the encoder angle.
TEST(FwClosedLoop, Fig4ProfileUnderLoadWithTheFirmwarePiLaw) {
  const Scenario sc = load_scenario(scenario("fig4_hinf_nominal.toml"));
  RunOptions o;
  o.design = "pi";
  o.angle = "true";
  o.plot = false;
  o.duration_s = short_mode() ? 2.0 : 0.0;  // 0: the full 10 s
  const Metrics m = run_scenario(sc, o, kApp);
  EXPECT_TRUE(m.faults.empty()) << (m.faults.empty() ? std::string() : m.faults[0].kind + " at t = " + std::to_string(m.faults[0].t_s));
  // measured 24.6 rpm over 10 s (the 150 Hz speed PI against the 5 Hz, 15 mN m load; the
  // C^2 blends add at most 2.8 rpm against the unblended (31) the runner compares with)
  EXPECT_LT(m.max_speed_err_rpm, 35.0);
  EXPECT_GT(m.peak_phase_current_A, 0.3);  // the load was carried
}

TEST(FwClosedLoop, FirmwareRefusesWhatADesignCannotDo) {
  const Scenario sc = load_scenario(scenario("fig4_hinf_nominal.toml"));
  RunOptions o;
  o.plot = false;
  o.duration_s = 0.01;
  o.design = "pi";
  o.angle = "estimated";
  EXPECT_THROW(run_scenario(sc, o, kApp), SimError);  // pi has no estimator
  o.angle = "true";
  o.design = "robust";  // robust is sensorless: its frame is its own estimate
  EXPECT_THROW(run_scenario(sc, o, kApp), SimError);
  o.design = "hinf9000";
  EXPECT_THROW(run_scenario(sc, o, kApp), SimError);
}

// A user's duty cycle (config/scenarios/examples/segments_duty_cycle.toml: hold, ramps to 1000
// and -500 rpm and back to 0, constant + speed-proportional load, load step) with the firmware
// PI law on the encoder: the firmware's reference (its `speed` commands, sent by the runner)
// agrees with the runner's model of its planner, the plant follows, and the load the emulator
// applied is the sum of the scenario's terms.
TEST(FwClosedLoop, SegmentsReferenceAndLoadTermsReachThePlant) {
  const Scenario sc = load_scenario(scenario("examples/segments_duty_cycle.toml"));
  RunOptions o;
  o.design = "pi";
  o.angle = "true";
  o.plot = false;
  o.decimation = 1;
  o.out_dir = (std::filesystem::temp_directory_path() / "hinf_fw_segments").string();
  const Metrics m = run_scenario(sc, o, kApp);
  EXPECT_TRUE(m.faults.empty()) << (m.faults.empty() ? std::string() : m.faults[0].kind);
  // measured 31.6 rpm after the 0.6 s settle time, at the 5 mN m load step (1.5 s: 4500 rad/s^2
  // on the 1.1e-6 kg m^2 rotor until the speed PI answers); a wrong target would be hundreds
  EXPECT_LT(m.max_speed_err_rpm, 40.0);
  const test::TraceCsv tr(o.out_dir + "/trace.csv");
  const std::size_t err = tr.column("speed_err_rpm");
  double max_err_ramps = 0;  // after the settle time, outside the 50 ms after the step
  for (std::size_t k = 0; k < tr.rows(); ++k) {
    const double tk = tr.at(k, tr.column("t_s"));
    if (tk >= 0.6 && !(tk >= 1.5 && tk < 1.55)) max_err_ramps = std::max(max_err_ramps, std::fabs(tr.at(k, err)));
  }
  // measured 1.68 rpm through the ramps (the loop's lag at 4000 rpm/s); a ramp to a wrong speed
  // or with wrong limits would leave tens of rpm
  EXPECT_LT(max_err_ramps, 2.5);
  const std::size_t t = tr.column("t_s"), ref = tr.column("omega_ref_rpm"), fw = tr.column("omega_ref_fw_rpm"),
                    w = tr.column("omega_rpm"), load = tr.column("load_Nm");
  double max_ref_diff = 0;
  int published = 0;
  for (std::size_t k = 1; k < tr.rows(); ++k) {
    if (std::isnan(tr.at(k, fw))) continue;
    ++published;
    max_ref_diff = std::max(max_ref_diff, std::fabs(tr.at(k, ref) - tr.at(k, fw)));
    // load of period k: 1 mN m + 2e-5 N m s * omega at the period's start (row k - 1's end) +
    // the 5 mN m step from 1.5 s; the trace keeps 7 significant digits (float)
    const double tk = tr.at(k, t) - 5e-5;  // the period's start
    const double expect = 1e-3 + 2e-5 * tr.at(k - 1, w) * (2 * M_PI / 60) + (tk >= 1.5 ? 5e-3 : 0.0);
    ASSERT_NEAR(tr.at(k, load), expect, 1e-6 * std::fabs(expect) + 1e-10) << "t = " << tr.at(k, t);
  }
  EXPECT_GT(published, 60000);
  // the firmware samples half a period before the runner's model: 4000 rpm/s * 25 us = 0.1 rpm
  // at full acceleration (measured 0.10); a period's offset would show 0.3
  EXPECT_LT(max_ref_diff, 0.15);
}

// The firmware starts moves only in RUN (from 0.3 s): a ramp at t = 0 stops the run with a
// message naming the segment.
TEST(FwClosedLoop, ARampBeforeTheDriveRunsNamesItsSegment) {
  Scenario sc = load_scenario(scenario("examples/segments_duty_cycle.toml"));
  sc.segments.erase(sc.segments.begin());  // the leading hold
  sc.moves = plan_segments(sc, sc.board.f_pwm_Hz);
  RunOptions o;
  o.plot = false;
  try {
    run_scenario(sc, o, kApp);
    FAIL() << "the run did not stop";
  } catch (const SimError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("segments_duty_cycle.toml:" + std::to_string(sc.segments[0].line) + ": [[segment]] ramp at t = 0 s"),
              std::string::npos) << msg;
    EXPECT_NE(msg.find("begin the list with a hold"), std::string::npos) << msg;
  }
}

}  // namespace
}  // namespace hinf::sim
