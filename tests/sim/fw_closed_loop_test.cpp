// Closed loop through the runner (as `hil run`) with the REAL firmware application
// (firmware/app, fixed point, hinf_fw_app) linked in: PI law, encoder angle (`true` source).
// Shorter runs under sanitizers (HINF_SIM_SHORT), same assertions.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>

#include "hal/hal.h"
#include "sim/runner.h"
#include "app_run_util.h"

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
  sc.load = LoadKind::none;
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

}  // namespace
}  // namespace hinf::sim
