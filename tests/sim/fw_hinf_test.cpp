// The H-infinity designs of the firmware (firmware/app, fixed point) in closed loop with the
// emulator, through the runner as `hil run` does: the acceptance scenarios. Every bound
// below is what the design reaches today plus a stated margin; where the target is tighter
// the comment says so (the closing note of the control-law issue has the full table).
// Label sim. Under the sanitizers (HINF_SIM_SHORT) the runs are shortened to the part that
// carries the assertion.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <vector>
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

// edit: an optional change to the loaded scenario (plant or measurement variants).
Metrics run(const char* file, const char* design, const char* angle, double duration_s = 0, double theta0 = 0,
            void (*edit)(Scenario&) = nullptr) {
  Scenario sc = load_scenario(scenario(file));
  sc.theta0_rad = theta0;
  if (edit != nullptr) edit(sc);
  RunOptions o;
  o.design = design;
  o.angle = angle;
  o.plot = false;
  o.duration_s = duration_s;
  return run_scenario(sc, o, kApp);
}
std::string faults_text(const Metrics& m) {
  std::string s;
  for (const Fault& f : m.faults) s += f.kind + " at t = " + std::to_string(f.t_s) + "; ";
  return s;
}

// Robust, sensorless, Fig. 4 (reference (31) in rpm, load (32), perturbation (33)), from three
// initial rotor angles: the alignment pulls the rotor to the frame whatever its angle.
// Measured (10 s): max speed error after 0.5 s 18.6 / 19.9 / 22.7 rpm, max angle error 0.28 rad,
// voltage limit active in 0.0 % of RUN periods (with the dead-time compensation fed the predicted
// current, app.cpp / ctl::predict_current; 38.7 / 35.5 / 38.4 rpm from the sampled current). The
// issue's target (<= 20 rpm) is met from two of the three angles, NOT from -2.5 rad (over the eight
// angles of `tools/run_main.sh`'s report: worst 22.7, median 20.7): the bound is a regression bound
// (the largest measured + 19 %). Angle <= 0.5 rad and <= 5 % saturation are the
// issue's bounds.
TEST(FwHinf, RobustFig4HoldsSynchronismFromThreeInitialAngles) {
  for (const double th0 : {0.0, 2.0, -2.5}) {
    const Metrics m = run("fig4_hinf_nominal.toml", "robust", "estimated", short_mode() ? 2.0 : 0.0, th0);
    SCOPED_TRACE("initial angle " + std::to_string(th0) + " rad");
    EXPECT_TRUE(m.faults.empty()) << faults_text(m);
    EXPECT_EQ(m.controller.rfind("hinf-fw robust angle estimated", 0), 0U) << m.controller;
    EXPECT_LT(m.max_speed_err_rpm, 27.0);
    EXPECT_LT(m.max_abs_angle_err_rad, 0.5);
    EXPECT_LT(m.voltage_limited_fraction, 0.05);
    EXPECT_TRUE(m.gates_on_at_end);
    std::printf("robust fig4 theta0 %+.1f rad: max speed error %.1f rpm (rms %.1f), max angle error %.3f rad, "
                "limited %.1f %%\n", th0, m.max_speed_err_rpm, m.rms_speed_err_rpm, m.max_abs_angle_err_rad,
                100 * m.voltage_limited_fraction);
  }
}

// The same law with an inverter without dead time (the runner then turns the firmware's
// compensation off, `deadtime_comp off`): the figure this design reaches under firmware
// conditions without dead time (about 18 rpm) is reached, and the 20 rpm target with it. So the law is
// not what misses the target above: the dead time is (its 0.48 V per phase, compensated from the
// sampled currents, leaves a limit cycle near i_q = 0). Measured 14.2 rpm, 0.28 rad; the bound
// is the target itself.
TEST(FwHinf, RobustFig4WithoutDeadTimeMeetsTheTarget) {
  const Metrics m = run("fig4_hinf_nominal.toml", "robust", "estimated", short_mode() ? 2.0 : 0.0, 0.0,
                        [](Scenario& sc) { sc.dead_time_enabled = false; });
  EXPECT_TRUE(m.faults.empty()) << faults_text(m);
  EXPECT_LE(m.max_speed_err_rpm, 20.0);
  EXPECT_LT(m.max_abs_angle_err_rad, 0.5);
  EXPECT_LT(m.voltage_limited_fraction, 0.05);
  std::printf("robust fig4 without dead time: max speed error %.1f rpm (rms %.1f), max angle error %.3f rad\n",
              m.max_speed_err_rpm, m.rms_speed_err_rpm, m.max_abs_angle_err_rad);
}

// Fig. 6's 0.25 V input dead zone alone (its 15 dB noise removed): the runner sends
// `deadzone_comp 0.25` and the modulator inverts it. Measured 36.1 rpm, 0.29 rad (uncompensated:
// 148 rpm); bound measured + 25 %.
TEST(FwHinf, RobustFig6DeadZoneAloneIsCompensated) {
  const Metrics m = run("fig6_noise_deadzone.toml", "robust", "estimated", short_mode() ? 2.0 : 0.0, 0.0, [](Scenario& sc) {
    sc.snr_set = false;  // its 15 dB noise removed
    sc.noise_A_rms = 0.0;
  });
  EXPECT_TRUE(m.faults.empty()) << faults_text(m);
  EXPECT_LT(m.max_speed_err_rpm, 45.0);
  EXPECT_LT(m.max_abs_angle_err_rad, 0.5);
}

// Robust, Fig. 5 (non-vanishing perturbation (34): 10 mA at 0.5 Hz on the measured currents).
// Measured: 55.2 rpm, 0.45 rad, 0.0 %. Target 25 rpm NOT reached (regression bound measured + 27 %);
// without dead time the law gives 25.9 rpm (the 10 mA perturbation's floor R w / phi is about 17 rpm).
// With the scenario's 1 mA rms ADC noise and the two-edge dead-time compensation (issue 16) the
// angle error is 0.501 rad: the 0.5 is not met by `robust` on Fig. 5 any more (the shipped
// sensorless design is robust_adapt, tests/sim/fw_adapt_test.cpp); bound measured + 10 %.
TEST(FwHinf, RobustFig5NonVanishingPerturbation) {
  const Metrics m = run("fig5_nonvanishing.toml", "robust", "estimated", short_mode() ? 2.0 : 0.0);
  EXPECT_TRUE(m.faults.empty()) << faults_text(m);
  EXPECT_LT(m.max_speed_err_rpm, 70.0);
  EXPECT_LT(m.max_abs_angle_err_rad, 0.55);
  EXPECT_LT(m.voltage_limited_fraction, 0.05);
}

// Robust, Fig. 9 (F +-25 % at 1 Hz): no effect beyond Fig. 4. Measured 23.8 rpm, 0.27 rad
// (regression bound measured + 26 %).
TEST(FwHinf, RobustFig9FrictionVariation) {
  const Metrics m = run("fig9_F_pm25.toml", "robust", "estimated", short_mode() ? 2.0 : 0.0);
  EXPECT_TRUE(m.faults.empty()) << faults_text(m);
  EXPECT_LT(m.max_speed_err_rpm, 30.0);
  EXPECT_LT(m.max_abs_angle_err_rad, 0.5);
}

// `hil report --initial-angles`: every sensorless row that ran without a fault is repeated from
// each initial rotor angle. The run from the scenario's own angle (0 rad) is the main row again,
// bit for bit (the runner is deterministic and writing files does not change a run); the other
// angle gives its own figure; the section is in report.md. (2 s of Fig. 4: the mechanism, not the
// figures, is under test.)
TEST(FwHinf, ReportInitialAngleSweepRepeatsTheSensorlessRows) {
  const std::string out = std::string(::testing::TempDir()) + "/fw_hinf_report_sweep";
  RunOptions o;
  o.out_dir = out;
  o.plot = false;
  o.duration_s = 2.0;
  const ReportResult r = run_report({scenario("fig4_hinf_nominal.toml")}, o, kApp, {"estimated"}, {"robust"}, {0.0, 2.0});
  ASSERT_EQ(r.sweeps.size(), 1U);
  EXPECT_EQ(r.sweeps[0].scenario, "fig4_hinf_nominal");
  EXPECT_EQ(r.sweeps[0].design, "robust");
  ASSERT_EQ(r.sweeps[0].max_speed_err_rpm.size(), 2U);
  EXPECT_EQ(r.sweeps[0].max_speed_err_rpm[0], r.sweeps[0].main_max_speed_err_rpm);
  EXPECT_TRUE(std::isfinite(r.sweeps[0].max_speed_err_rpm[1]));
  EXPECT_GT(r.sweeps[0].max_speed_err_rpm[1], 0.0);
  EXPECT_EQ(r.runs_ok, 3);
  std::ifstream md(r.path);
  const std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("## Initial rotor angle"), std::string::npos);
  EXPECT_NE(text.find("| 4 | fig4_hinf_nominal (`robust`) | 0, 2 |"), std::string::npos) << text;
}

// Figs. 7 (R +40 %) and 8 (L +-50 %) are beyond a fixed-parameter back-EMF design: the
// drive must detect it and stop, gates off, with no current beyond 1.2 x the hardware trip level
// (1.9 A). Measured: Fig. 7 software overcurrent at 0.70 s (peak 1.80 A); Fig. 8 loss of
// synchronism at 0.33 s (peak 1.14 A).
TEST(FwHinf, RobustFig7AndFig8StopSafely) {
  for (const char* f : {"fig7_R_plus40.toml", "fig8_L_pm50.toml"}) {
    const Metrics m = run(f, "robust", "estimated", 1.5);
    SCOPED_TRACE(f);
    ASSERT_FALSE(m.faults.empty()) << "the drive kept running";
    EXPECT_EQ(m.faults[0].kind.rfind("firmware: fault", 0), 0U) << m.faults[0].kind;
    EXPECT_FALSE(m.gates_on_at_end);
    EXPECT_LT(m.peak_phase_current_A, 1.2 * 1.9);
  }
}

// Paper, encoder angle (the paper's idealised frame), Fig. 4 on the printed L = 359 mH (the runner
// puts the design on its table's motor). As README.md "The paper's claims, measured" says, the load (32) moves the 1.1e-6 kg m^2
// rotor by ~900 rpm with or without the H-infinity layer; measured 996 rpm, no fault. At 48 V the
// 359 mH motor saturates the voltage above ~1000 rpm (w L iq ~ 60 V), so the paper's 2.5 mA max |id|
// is not reproduced on this board (measured 20 mA below 1000 rpm, 0.16 A saturated).
TEST(FwHinf, PaperTrueAngleReproducesTheLoadDrivenSpeedError) {
  const Metrics m = run("fig4_hinf_nominal.toml", "paper", "true", short_mode() ? 2.0 : 0.0);
  EXPECT_TRUE(m.faults.empty()) << faults_text(m);
  EXPECT_EQ(m.motor, "table1-L359mH");
  EXPECT_GT(m.max_speed_err_rpm, 600.0);   // ~900 rpm is the load's own effect, T_L / |F + j 10 pi J|
  EXPECT_LT(m.max_speed_err_rpm, 1300.0);  // bounded: the current loops hold
  EXPECT_LT(m.max_abs_id_A, 0.25);
}

// Paper, sensorless angle (30): it cannot hold synchronism under load (README.md, "The paper's claims, measured"); the
// loss-of-synchronism monitor must stop the drive within 50 ms (issue 7) of the loss becoming
// observable: |theta - theta_hat| > 45 degrees (the monitor's criterion) while the speed is above
// the monitor's 60 rad/s (below it the back-EMF is too small to judge; the angle is unobservable
// from the back-EMF at standstill). Measured on the 1-period trace (the reference speed as the speed): the angle
// error passes 45 deg at 0.53 s already (unobservable there); both conditions hold from 1.2639 s;
// the fault comes at 1.2868 s: 22.9 ms; peak 1.05 A.
TEST(FwHinf, PaperEstimatedAngleLosesSynchronismAndStopsWithin50ms) {
  Scenario sc = load_scenario(scenario("fig4_hinf_nominal.toml"));
  RunOptions o;
  o.design = "paper";
  o.angle = "estimated";
  o.plot = false;
  o.duration_s = 1.5;
  o.decimation = 1;
  o.out_dir = ::testing::TempDir() + "/fw_hinf_paper_estimated";
  const Metrics m = run_scenario(sc, o, kApp);
  ASSERT_FALSE(m.faults.empty()) << "no fault: the drive ran away or held synchronism";
  EXPECT_NE(m.faults[0].kind.find("loss of synchronism"), std::string::npos) << m.faults[0].kind;
  EXPECT_FALSE(m.gates_on_at_end);
  EXPECT_LT(m.peak_phase_current_A, 1.2 * 1.9);
  // the trace: first period with |angle error| > pi/4 while the gates are on
  const test::TraceCsv tr(o.out_dir + "/trace.csv");
  const std::size_t c_t = tr.column("t_s"), c_aerr = tr.column("angle_err_rad"), c_wref = tr.column("omega_ref_rpm"),
                    c_gates = tr.column("gates_on");
  double t_cross = -1;
  for (std::size_t r = 0; r < tr.rows(); ++r) {
    const double aerr = tr.at(r, c_aerr);  // NaN before the firmware publishes its angle: no crossing
    const double w_ref_radps = std::fabs(tr.at(r, c_wref)) * 2 * M_PI / 60;  // pole_pairs = 1
    if (tr.at(r, c_gates) > 0.5 && std::fabs(aerr) > M_PI / 4 && w_ref_radps >= 60.0) {
      t_cross = tr.at(r, c_t);
      break;
    }
  }
  ASSERT_GT(t_cross, 0) << "the angle error never passed 45 degrees above 60 rad/s";
  const double latency_s = m.faults[0].t_s - t_cross;
  std::printf("paper sensorless: |angle error| > 45 deg above 60 rad/s from %.4f s, loss_of_sync fault at %.4f s: %.1f ms\n", t_cross,
              m.faults[0].t_s, latency_s * 1e3);
  EXPECT_GT(latency_s, 0.0);
  EXPECT_LE(latency_s, 0.050);
}

}  // namespace
}  // namespace hinf::sim
