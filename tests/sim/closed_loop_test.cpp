// Closed loop through the runner (as `hil run`) with the linked application (the stand-in until
// the control-law issue lands). Shorter runs under sanitizers (HINF_SIM_SHORT), same assertions.
#include <gtest/gtest.h>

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

TEST(SimClosedLoop, Fig4ScenarioWithTrueAngleTracksTheReference) {
  const Scenario sc = load_scenario(scenario("fig4_hinf_nominal.toml"));
  RunOptions o;
  o.angle = "true";
  o.plot = false;
  o.duration_s = short_mode() ? 1.5 : 0.0;  // 0: the scenario's full 10 s
  const Metrics m = run_scenario(sc, o, kApp);
  EXPECT_TRUE(m.faults.empty());
  // The stand-in's 150 Hz speed PI keeps the load (32) to about 25 rpm on this motor; 60 rpm
  // leaves room for tuning changes and would still catch a broken plant (errors of 100s of rpm).
  EXPECT_LT(m.max_speed_err_rpm, 60.0);
  EXPECT_GT(m.peak_phase_current_A, 0.3);  // the load was really carried
  EXPECT_TRUE(m.angle_published);
  EXPECT_LT(m.max_abs_angle_err_rad, 1e-6);  // the encoder angle is the true angle (q32 resolution)
  EXPECT_LT(std::fabs(m.energy_balance_rel_err), 1e-3);
}

TEST(SimClosedLoop, Fig6NoiseAndDeadZoneStayBounded) {
  const Scenario sc = load_scenario(scenario("fig6_noise_deadzone.toml"));
  RunOptions o;
  o.angle = "true";
  o.plot = false;
  o.duration_s = short_mode() ? 1.0 : 2.0;
  const Metrics m = run_scenario(sc, o, kApp);
  EXPECT_TRUE(m.faults.empty());
  EXPECT_LT(m.max_speed_err_rpm, 300.0);  // "bounded": 15 dB noise makes the PI loops noisy
}

TEST(SimClosedLoop, StandInRefusesTheEstimatedAngle) {
  const Scenario sc = load_scenario(scenario("fig4_hinf_nominal.toml"));
  RunOptions o;
  o.plot = false;
  o.duration_s = 0.01;
  o.angle = "estimated";
  EXPECT_THROW(run_scenario(sc, o, kApp), SimError);
}

}  // namespace
}  // namespace hinf::sim
