// Fault-injection suite (label `faults`): each scenario of config/scenarios/faults/ injects one
// fault into the emulator (host_sim/README.md, "Fault injection") while the REAL firmware
// application (firmware/app, fixed point, design pi, angle true) runs a constant 1000 rpm. Each
// test asserts the fault code the firmware reports, the gate-off latency and the peak phase
// current after the injection against issue 7's targets, and prints one row of the table
//     fault | code | gate-off latency (periods) | detection (periods) | peak / i_trip | switch peak
// (run the binary directly to get the whole table at the end:
//     build/host/tests/faults/faults_tests).
// Targets (issue 7): gate-off within 1 PWM period of the overcurrent condition, the same period
// for the hardware break; within 2 periods of the bus crossing its limit; within 50 ms for a
// stall; no phase current above 1.2 x i_trip. Where a protection has no target in the issue, the
// bound and its reason are in the case.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "app/app_state.h"
#include "hal/hal.h"
#include "hal_host/registers.h"
#include "sim/outcome.h"
#include "sim/runner.h"

namespace hinf::sim {
namespace {

using app::FaultCode;
const AppHooks kApp{&hinf::app::init, &hinf::app::isr_adc_eoc, &hinf::app::background};
constexpr double kTs = 50e-6;  // 20 kHz (board file)

std::string scenario(const std::string& name) { return std::string(HINF_SOURCE_DIR) + "/config/scenarios/faults/" + name + ".toml"; }

struct Row {
  std::string name, code, latency, detect, peak, sw;
};
std::vector<Row>& rows() {
  static std::vector<Row> r;
  return r;
}
std::string fmt(double v, const char* f = "%.3g") {
  if (std::isnan(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

FaultResult run(const std::string& name, Metrics* out = nullptr, const char* design = "pi", const char* angle = "true") {
  const Scenario sc = load_scenario(scenario(name));
  RunOptions o;
  o.design = design;
  o.angle = angle;
  o.plot = false;
  const Metrics m = run_scenario(sc, o, kApp);
  if (out) *out = m;
  EXPECT_GE(m.injected.size(), 1U);
  // the scenario declares the fault it ends in, so that `hil run` on it exits 0
  EXPECT_NE(sc.expect_faults, std::vector<std::string>{"none"}) << name << ": no [expect] fault";
  const Outcome oc = outcome(sc, m);
  EXPECT_TRUE(oc.as_expected) << name << ": " << describe(oc);
  const FaultResult r = m.injected.empty() ? FaultResult{} : m.injected.back();  // the last injected fault carries the measurement
  Row row{name, r.fault_code >= 0 ? std::to_string(r.fault_code) + " " + r.fault_text : (r.watchdog ? "watchdog (emulator)" : "none"),
          r.gates_were_off ? std::string("gates never on") : fmt(r.latency_periods, "%.4g") + " (from condition " + fmt(r.latency_from_condition_periods, "%.3g") + ")",
          fmt(r.detect_latency_periods, "%.4g"), fmt(r.peak_over_trip, "%.3f") + " (" + fmt(r.peak_phase_current_A, "%.3f") + " A)",
          r.peak_switch_current_A > 0 ? fmt(r.peak_switch_current_A, "%.1f") + " A" : "-"};
  std::printf("[ faults ] | %s | %s | gate-off %s periods | detect %s | peak/trip %s | switch %s |\n", row.name.c_str(),
              row.code.c_str(), row.latency.c_str(), row.detect.c_str(), row.peak.c_str(), row.sw.c_str());
  std::printf("[ faults ]   line: %s\n", r.fault_line.c_str());
  rows().push_back(row);
  return r;
}

[[maybe_unused]] int code(FaultCode f) { return static_cast<int>(f); }
constexpr double kPeakMaxOverTrip = 1.2;  // issue 7

class Table : public ::testing::Environment {
 public:
  void TearDown() override {
    if (rows().empty()) return;
    std::printf("\n| fault scenario | code reported | gate-off latency, PWM periods from injection (from the trip condition) | "
                "detection, periods | peak phase current / i_trip (A) | shoot-through switch current |\n|---|---|---|---|---|---|\n");
    for (const Row& r : rows()) {
      std::printf("| %s | %s | %s | %s | %s | %s |\n", r.name.c_str(), r.code.c_str(), r.latency.c_str(), r.detect.c_str(),
                  r.peak.c_str(), r.sw.c_str());
    }
  }
};
const auto* const kTable = ::testing::AddGlobalTestEnvironment(new Table);

// Parses "key=<int>" from a fault line's snapshot; fails the test if absent.
long field(const FaultResult& r, const std::string& key) {
  const std::size_t p = r.fault_line.find(" " + key + "=");
  EXPECT_NE(p, std::string::npos) << key << " in '" << r.fault_line << "'";
  return p == std::string::npos ? 0 : std::atol(r.fault_line.c_str() + p + key.size() + 2);
}
void expect_common(const FaultResult& r) {
  EXPECT_LE(r.peak_over_trip, kPeakMaxOverTrip) << r.kind;
  EXPECT_FALSE(r.fault_line.empty()) << "the firmware reported no fault line";
  EXPECT_NE(r.snapshot.find("state="), std::string::npos) << r.fault_line;
}

// Hardware break: the comparator opens all switches at the instant the shoot-through appears
// (located inside the integration interval), i.e. in the same period: 0 periods from the
// condition. The firmware then reports break_input. The shoot-through itself is a resistive step
// (no inductance in the short's path): only its duration is limited, so its amplitude
// (V_bus / 0.5 ohm = 96 A) is printed, not asserted; the motor phase currents are.
TEST(Faults, ShortToPlusBusTripsTheHardwareBreakInTheSamePeriod) {
  const FaultResult r = run("short_plus_a");
  EXPECT_EQ(r.fault_code, code(FaultCode::break_input)) << r.fault_line;
  EXPECT_LE(r.latency_from_condition_periods, 1e-9);
  EXPECT_LE(r.latency_periods, 1.0);  // the low switch of leg a conducts in every period
  EXPECT_GT(r.peak_switch_current_A, 50.0);
  expect_common(r);
}
TEST(Faults, ShortToGroundTripsTheHardwareBreakInTheSamePeriod) {
  const FaultResult r = run("short_minus_b");
  EXPECT_EQ(r.fault_code, code(FaultCode::break_input)) << r.fault_line;
  EXPECT_LE(r.latency_from_condition_periods, 1e-9);
  EXPECT_LE(r.latency_periods, 1.0);
  expect_common(r);
}
// Without the hardware break the low-side shunt of leg a carries the shoot-through at the ADC
// sample (the low switch conducts at the counter peak): the software overcurrent turns the gates
// off in that period's ISR, within 1 period of the condition (issue 7 target).
TEST(Faults, ShortWithoutHardwareBreakSoftwareOvercurrentWithinOnePeriod) {
  const FaultResult r = run("short_plus_a_no_break");
  EXPECT_EQ(r.fault_code, code(FaultCode::overcurrent)) << r.fault_line;
  EXPECT_LE(r.latency_from_condition_periods, 1.0);
  EXPECT_LT(field(r, "i_a_mA"), -1760) << "the snapshot holds the tripping (saturated negative) reading of phase a";
  expect_common(r);
}
// Bus faults: within 2 periods of the bus crossing the board's limit (issue 7).
TEST(Faults, BusSagUndervoltageWithinTwoPeriods) {
  const FaultResult r = run("bus_sag");
  EXPECT_EQ(r.fault_code, code(FaultCode::bus_undervoltage)) << r.fault_line;
  EXPECT_LE(r.latency_from_condition_periods, 2.0);
  EXPECT_LT(field(r, "v_bus_mV"), 10000);
  expect_common(r);
}
TEST(Faults, BusSurgeOvervoltageWithinTwoPeriods) {
  const FaultResult r = run("bus_surge");
  EXPECT_EQ(r.fault_code, code(FaultCode::bus_overvoltage)) << r.fault_line;
  EXPECT_LE(r.latency_from_condition_periods, 2.0);
  EXPECT_GT(field(r, "v_bus_mV"), 52000);
  expect_common(r);
}
// Stall: within 50 ms of the injection (issue 7): 1000 periods.
TEST(Faults, LockedRotorStallWithin50ms) {
  const FaultResult r = run("locked_rotor");
  EXPECT_EQ(r.fault_code, code(FaultCode::stall)) << r.fault_line;
  EXPECT_LE(r.latency_periods, 0.050 / kTs);
  EXPECT_EQ(field(r, "omega_mrad_s"), 0) << "a locked rotor reads zero speed";
  expect_common(r);
}
// Sensorless (design robust): a locked rotor, or a load beyond the motor's torque, leaves the
// frame turning without the back-EMF it expects. Two protections can see it: the software
// overcurrent (the law pushes current into the stalled rotor) and the loss-of-synchronism
// monitor (app/sync.h: ~3 ms filter + 20 ms window, main loop, then one period to the gates).
// Whichever acts first must stop the drive within the 50 ms (loss of synchronism/stall).
void expect_sensorless_stop(const FaultResult& r) {
  EXPECT_TRUE(r.fault_code == code(FaultCode::loss_of_sync) || r.fault_code == code(FaultCode::overcurrent) ||
              r.fault_code == code(FaultCode::overspeed)) << r.fault_line;
  EXPECT_LE(r.latency_periods, 0.050 / kTs);
  // the snapshot's speed is the one the drive ran on: the control frame's (there is no encoder;
  // its estimate stays 0). Measured: the frame running away, 571 and 221 rad/s.
  EXPECT_GT(std::labs(field(r, "omega_mrad_s")), 10000L) << r.fault_line;
  expect_common(r);
}
TEST(Faults, SensorlessLockedRotorStopsWithin50ms) {
  expect_sensorless_stop(run("locked_rotor_sensorless", nullptr, "robust", "estimated"));
}
TEST(Faults, SensorlessLoadStepStopsWithin50ms) {
  expect_sensorless_stop(run("load_step_sensorless", nullptr, "robust", "estimated"));
}
// The loss-of-synchronism monitor as the only detector: on a 12 V bus the voltage limit keeps the
// currents of a locked rotor below 6.8 V / 4.3 ohm = 1.58 A, under the software overcurrent, so
// no other protection sees the lost frame (with the monitor off the drive runs to the end). The
// lost frame is by chance consistent for a few ms at a time: the monitor's up/down count still
// trips (on the code before, whose count restarted at every consistent period, 5 of the 12 points
// of the fault matrix, 750 / 1000 / 1500 rpm, ran to the end undetected).
TEST(Faults, SensorlessLockedRotorOnALowBusLossOfSyncIsTheDetector) {
  const FaultResult r = run("locked_rotor_sensorless_12V", nullptr, "robust", "estimated");
  EXPECT_EQ(r.fault_code, code(FaultCode::loss_of_sync)) << r.fault_line;
  EXPECT_LE(r.latency_periods, 0.050 / kTs);
  EXPECT_LT(r.peak_phase_current_A, 1.1 * 1.6) << "below the software overcurrent: no other detector";
  expect_common(r);
}
TEST(Faults, LoadStepBeyondTheTorqueStallWithin50ms) {
  const FaultResult r = run("load_step");
  EXPECT_EQ(r.fault_code, code(FaultCode::stall)) << r.fault_line;
  EXPECT_LE(r.latency_periods, 0.050 / kTs);
  expect_common(r);
}
// Open phase: no target in the issue. Bound 50 ms: the detector decides over 1/3 electrical
// turn (20 ms at 1000 rpm, one pole pair) plus one period to the gates; 50 ms leaves room for a
// window that started just before the injection (then the next window decides).
TEST(Faults, OpenPhaseDetectedWithin50msAndNamesThePhase) {
  const FaultResult r = run("open_phase_c");
  EXPECT_EQ(r.fault_code, code(FaultCode::open_phase)) << r.fault_line;
  EXPECT_EQ(field(r, "detail"), 2) << "phase c";
  EXPECT_LE(r.latency_periods, 0.050 / kTs);
  expect_common(r);
}
// A current channel stuck at the zero count: the other two phases' currents no longer sum to
// zero with it, which the phase-sum check (drive/protections.h) sees long before the open-phase
// window (that one needs 1/3 turn); plausibility budget 50 ms. The detail is the residual in
// counts (the missing i_a, |i| < 0.6 A here: |detail| < 600).
TEST(Faults, StuckCurrentChannelDetectedByThePhaseSumWithin50ms) {
  const FaultResult r = run("adc_stuck_ia");
  EXPECT_EQ(r.fault_code, code(FaultCode::phase_sum)) << r.fault_line;
  EXPECT_NE(field(r, "detail"), 0);
  EXPECT_LT(std::labs(field(r, "detail")), 600);
  EXPECT_LE(r.latency_periods, 0.050 / kTs);
  expect_common(r);
}
// Offset at start: the calibration (256 periods, gates off) rejects it; the gates never turn on.
TEST(Faults, CurrentOffsetAtStartRefusedBeforeTheGatesTurnOn) {
  const FaultResult r = run("adc_offset_start");
  EXPECT_EQ(r.fault_code, code(FaultCode::offset_out_of_range)) << r.fault_line;
  EXPECT_TRUE(r.gates_were_off);
  EXPECT_LT(r.peak_phase_current_A, 1e-9) << "the gates never turned on";
  EXPECT_NEAR(r.detect_latency_periods, 256.0, 0.5);  // `run` taken in period 1, 256 calibration periods
  EXPECT_NEAR(field(r, "detail"), 300, 3);            // mean deviation, counts (+-3: 1 mA noise)
  expect_common(r);
}
// Corrupted gain table: the boot check fails, the drive refuses to run (never leaves fault).
TEST(Faults, CorruptedTableFailsTheBootCheckAndTheDriveRefusesToRun) {
  Metrics m;
  const FaultResult r = run("table_corrupt", &m);
  EXPECT_EQ(r.fault_code, code(FaultCode::table_check)) << r.fault_line;
  EXPECT_NE(r.fault_line.find("CRC mismatch"), std::string::npos) << r.fault_line;
  EXPECT_LT(r.peak_phase_current_A, 1e-9) << "the gates never turned on";
  EXPECT_NEAR(r.t_fault_state_s, kTs, 1e-12) << "in fault from the first period";
  EXPECT_EQ(hal::g_probes.value[static_cast<std::size_t>(hal::Probe::drive_state)], 5) << "still in fault at the end";
  expect_common(r);
}
// Watchdog: the main loop stops; the emulated IWDG (50 ms, as the STM32's) forces the gates off.
// Bound: 50 ms + 1 period (the emulator checks the timeout at each period start).
TEST(Faults, MainLoopHangTripsTheWatchdog) {
  Metrics m;
  const FaultResult r = run("main_loop_hang", &m);
  EXPECT_TRUE(r.watchdog);
  EXPECT_LE(r.latency_periods, 0.050 / kTs + 1.0);
  EXPECT_GE(r.latency_periods, 0.050 / kTs - 1.0) << "not before the timeout";
  bool reported = false;
  for (const auto& f : m.faults) reported = reported || f.kind.rfind("watchdog", 0) == 0;
  EXPECT_TRUE(reported) << "faults[] records the watchdog";
  EXPECT_LE(r.peak_over_trip, kPeakMaxOverTrip);
  // the firmware's side (not the emulator's model): it started the watchdog and kicked it from
  // its main loop until the hang (the last kick within 1 ms of it: the main loop runs every period)
  const auto& regs = hal::host::regs();
  EXPECT_TRUE(regs.wdg_running) << "the firmware started the watchdog";
  EXPECT_GT(regs.wdg_kicks, 1000U) << "kicked every main-loop pass before the hang";
  const double t_hang = 0.6;  // main_loop_hang.toml
  EXPECT_NEAR(regs.wdg_last_kick_us * 1e-6, t_hang, 1e-3) << "no kick after the hang";
}
// Keep-alive: 20 ms after the last command (a ping every 5 ms until 0.6 s), plus 2 periods
// (main-loop detection, then the ISR).
TEST(Faults, KeepaliveLostCommandTimeout) {
  const FaultResult r = run("command_timeout");
  EXPECT_EQ(r.fault_code, code(FaultCode::command_timeout)) << r.fault_line;
  EXPECT_LE(r.latency_periods, 0.020 / kTs + 2.0);
  EXPECT_EQ(field(r, "detail"), 20) << "the keep-alive time";
  expect_common(r);
}
// Issue 14, hole 1: phase b shorted to ground, no hardware break. The low-side shunt of b misses
// the share of b's current the short carries while its low switch conducts (at the sample), so
// the three phase currents no longer sum to zero: the phase-sum check (drive/protections.h) turns
// the gates off (on the code before it, the gates stayed on to the end with ~96 A through the high
// switch every period). Plausibility budget 50 ms.
TEST(Faults, ShortToGroundWithoutBreakPhaseSumWithin50ms) {
  const FaultResult r = run("short_minus_b_no_break");
  EXPECT_EQ(r.fault_code, code(FaultCode::phase_sum)) << r.fault_line;
  EXPECT_LE(r.latency_periods, 0.050 / kTs);
  expect_common(r);
}
// Hole 9: a current offset that steps (+150 counts) or drifts (6000 counts/s) during RUN: the sum
// of the phase currents is the offset; the detail is the residual in counts.
TEST(Faults, OffsetStepDuringRunPhaseSumWithin50ms) {
  const FaultResult r = run("adc_offset_ib_run");
  EXPECT_EQ(r.fault_code, code(FaultCode::phase_sum)) << r.fault_line;
  EXPECT_LE(r.latency_periods, 0.050 / kTs);
  EXPECT_NEAR(field(r, "detail"), 150, 60) << "the residual is the offset (+- noise and the 0.6 A of current ripple in the sum)";
  expect_common(r);
}
TEST(Faults, OffsetDriftDuringRunPhaseSumWithin50ms) {
  const FaultResult r = run("adc_drift_ic");
  EXPECT_EQ(r.fault_code, code(FaultCode::phase_sum)) << r.fault_line;
  EXPECT_LE(r.latency_periods, 0.050 / kTs);
  expect_common(r);
}
// A phase-to-phase short with the break: the bus across the short trips it in the same period.
TEST(Faults, PhaseToPhaseShortTripsTheHardwareBreak) {
  const FaultResult r = run("phase_short_ab");
  EXPECT_EQ(r.fault_code, code(FaultCode::break_input)) << r.fault_line;
  EXPECT_LE(r.latency_from_condition_periods, 1e-9);
  expect_common(r);
}
// Hole 7: a load driving the rotor past protection.overspeed_rpm (7500 rpm): the overspeed fault,
// 5 ms of persistence (drive/protections.h) + 2 periods after the true speed crossed the limit.
TEST(Faults, OverhaulingLoadOverspeedFault) {
  const FaultResult r = run("overspeed_overhauling");
  EXPECT_EQ(r.fault_code, code(FaultCode::overspeed)) << r.fault_line;
  EXPECT_LE(r.latency_from_condition_periods, 0.005 / kTs + 2.0);
  EXPECT_GT(field(r, "omega_mrad_s"), 785000) << "the snapshot speed is above 7500 rpm";
  expect_common(r);
}
// Hole 8: with -0.5 N m the first fault stops the drive and the rotor runs away; what it
// rectifies raises the soft bus past v_bus_max_V while in fault. The ISR's checks keep running in
// fault: each later fault is reported once, in order, with the bus voltage (on the code before,
// nothing was reported after the first fault).
TEST(Faults, RegenerationIntoASoftBusReportedWhileInFault) {
  const FaultResult r = run("regen_soft_bus");
  ASSERT_FALSE(r.later_lines.empty()) << r.fault_line;
  bool bus = false;
  for (const std::string& l : r.later_lines) {
    std::printf("[ faults ]   later: %s\n", l.c_str());
    if (l.find("code=" + std::to_string(code(FaultCode::bus_overvoltage)) + " ") != std::string::npos) {
      bus = true;
      EXPECT_GT(std::atol(l.c_str() + l.find("v_bus_mV=") + 9), 52000) << l;
    }
    EXPECT_NE(l.find(" in_fault=" + std::to_string(r.fault_code)), std::string::npos) << l;
  }
  EXPECT_TRUE(bus) << "the bus overvoltage while in fault";
  std::vector<std::string> sorted = r.later_lines;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(std::unique(sorted.begin(), sorted.end()), sorted.end()) << "each later fault once";
  // (no peak bound here: with the gates off the load keeps driving the rotor, and the diodes carry
  // what it rectifies, ~3.5 A at 24 000 rpm; the table prints it)
  EXPECT_NE(r.snapshot.find("state=run"), std::string::npos) << r.fault_line;
}
// Hole 8, the regenerative current limit (firmware/drive/regen.h): at 3300 rpm a load of
// -0.11 N m drives the rotor while the source cannot take current back (a 1000 uF bus capacitor
// alone takes what the drive regenerates). Without the limit the bus reaches the 52 V trip ~20 ms
// after the load (bus_overvoltage); with it the braking current falls to zero as the bus crosses
// 49.5 .. 51.5 V, the bus stays below the trip and the drive keeps running: the load wins, the
// rotor speeds up until friction holds it (0.11 N m / F = 700 rad/s, 6690 rpm, below the 7500 rpm
// overspeed limit).
// iq_tol_A: the braking current left at the end (the loop's dither about zero; with an estimated
// frame also the part of the d current its angle error puts on q).
// v_peak_V (when given): the bus peak after the load step.
static void expect_regen_limited(const std::string& design, const std::string& angle, double iq_tol_A,
                                 double* v_peak_V = nullptr) {
  const Scenario sc = load_scenario(scenario("regen_limit_diode_bus"));
  RunOptions o;
  o.design = design;
  o.angle = angle;
  o.plot = false;
  o.decimation = 1;
  o.out_dir = ::testing::TempDir() + "regen_limit_diode_bus_" + design;
  const Metrics m = run_scenario(sc, o, kApp);
  EXPECT_TRUE(outcome(sc, m).as_expected) << describe(outcome(sc, m));
  EXPECT_TRUE(m.faults.empty()) << m.faults.front().kind;
  EXPECT_TRUE(m.gates_on_at_end);
  std::FILE* f = std::fopen((o.out_dir + "/trace.csv").c_str(), "r");
  ASSERT_NE(f, nullptr);
  char line[4096];
  ASSERT_NE(std::fgets(line, sizeof line, f), nullptr);
  // columns by name (host_sim/README.md, trace.csv)
  std::vector<std::string> cols;
  for (char* t = std::strtok(line, ",\n"); t; t = std::strtok(nullptr, ",\n")) cols.emplace_back(t);
  auto col = [&](const char* n) { return static_cast<std::size_t>(std::find(cols.begin(), cols.end(), n) - cols.begin()); };
  const std::size_t kt = col("t_s"), kv = col("v_bus_V"), kw = col("omega_rpm"), kq = col("i_q_A");
  ASSERT_LT(std::max({kt, kv, kw, kq}), cols.size());
  double v_peak = 0, w_end = 0, iq_end = 0;
  while (std::fgets(line, sizeof line, f)) {
    std::vector<double> x;
    for (char* t = std::strtok(line, ",\n"); t; t = std::strtok(nullptr, ",\n")) x.push_back(std::atof(t));
    if (x.size() < cols.size()) continue;
    if (x[kt] >= 0.7) v_peak = std::max(v_peak, x[kv]);
    w_end = x[kw];
    iq_end = x[kq];
  }
  std::fclose(f);
  std::printf("[ faults ] | regen_limit_diode_bus (%s) | none |", design.c_str());
  std::printf(" bus peak %.3f V | end: %.0f rpm, i_q %.4f A |\n", v_peak, w_end, iq_end);
  EXPECT_GT(v_peak, sc.board.regen_limit_start_V) << "the bus entered the band: the limit acted";
  EXPECT_LT(v_peak, sc.board.v_bus_max_V) << "below the overvoltage trip";
  EXPECT_GT(w_end, 6000.0) << "the load wins over the limited braking";
  EXPECT_LT(w_end, 0.95 * sc.board.overspeed_rpm) << "friction holds the rotor below the overspeed limit";
  EXPECT_LT(std::fabs(iq_end), iq_tol_A) << "no braking current left";
  if (v_peak_V != nullptr) *v_peak_V = v_peak;
}
TEST(Faults, RegenerationLimitedAsTheBusRisesNoOvervoltage) { expect_regen_limited("pi", "true", 0.05); }
// The sensorless robust_adapt law holds the limit in its own current limit (its predicted q
// current, Law::kLimitsBraking; beyond the band a small motoring current): about 0.3 rad of frame
// error at 6600 rpm puts ~0.1 A of its 0.3 A d current on q.
TEST(Faults, RegenerationLimitedSensorlessAdaptNoOvervoltage) { expect_regen_limited("robust_adapt", "estimated", 0.1); }
// The non-adaptive robust law holds it in its command (the q current it predicts at k+2,
// Law::kLimitsBraking), its reference-angle integrator x5 held while it clips, so its frame
// follows the rotor at twice the reference speed (~0.68 rad of frame error at 6570 rpm, below the
// loss-of-synchronism monitor's 45 deg). On the code before it tripped bus_overvoltage at 0.73 s.
// Margin: the bus peaks 0.18 V below the trip (51.82 V); at least 0.1 V (6 ADC counts, several
// times the bus sample's noise) is asserted, so a near miss fails.
TEST(Faults, RegenerationLimitedSensorlessRobustNoOvervoltage) {
  double v_peak_V = 0.0;
  expect_regen_limited("robust", "estimated", 0.1, &v_peak_V);
  EXPECT_LT(v_peak_V, load_scenario(scenario("regen_limit_diode_bus")).board.v_bus_max_V - 0.1) << "margin to the trip";
}

// Hole 9, a bus channel stuck at nominal hiding a real surge to 60 V (the bus sample carries
// 1 count rms of noise, so the channel is live in the calibration): the surge never shows on the
// stuck channel (no bus_overvoltage); the stuck check (app/protect.h: 10 ms unchanged) turns the
// gates off within 50 ms of the channel sticking (on the code before, the drive ran to the end).
TEST(Faults, StuckBusChannelHidingASurgeDetectedWithin50ms) {
  const FaultResult r = run("bus_stuck_surge");
  EXPECT_EQ(r.fault_code, code(FaultCode::bus_sensor_stuck)) << r.fault_line;
  EXPECT_LE(r.latency_periods, 0.05 / kTs);
  EXPECT_GE(r.latency_periods, 200.0) << "not before the 10 ms of the check";
  EXPECT_EQ(field(r, "detail"), 3097) << "the stuck reading";
  expect_common(r);
}
// Hole 9, a bus channel stuck from power-on (it never shows its noise, so the stuck check above
// would stay disarmed): with the parameter bus_live_check on (the board's channel is known to be
// live) the quiet calibration refuses the start at ALIGN's first record, before the gates switch
// and before the surge the stuck reading would hide (on the code before, the drive ran blind).
// The same scenario with the channel healthy (noisy) runs to the end: the check passes a live channel.
TEST(Faults, BusChannelStuckFromBootRefusesTheStartWhenDeclaredLive) {
  const FaultResult r = run("bus_stuck_from_boot");
  EXPECT_EQ(r.fault_code, code(FaultCode::bus_sensor_stuck)) << r.fault_line;
  EXPECT_EQ(field(r, "detail"), 3097) << "the stuck reading";
  EXPECT_NE(r.snapshot.find("state=align"), std::string::npos) << "refused at the start: " << r.fault_line;
  EXPECT_TRUE(r.gates_were_off) << "the gates never switched";
  Scenario sc = load_scenario(scenario("bus_stuck_from_boot"));
  sc.faults.clear();
  sc.expect_faults = {"none"};
  RunOptions o;
  o.plot = false;
  const Metrics m = run_scenario(sc, o, kApp);
  EXPECT_TRUE(m.faults.empty()) << m.faults.front().kind;
  EXPECT_TRUE(m.gates_on_at_end);
}
// Hole 9, the bus reading against what the current response implies: the channel reads 1300
// counts low (48 V reads 27.9 V, inside the 10 .. 52 V window and still noisy, so neither the
// thresholds nor the stuck check see it); the modulator then applies 1.72 times the voltage the
// firmware believes, and the voltage equation in the encoder's frame disagrees (app/sync.h
// EmfMonitor, the scale test): bus_implausible within 50 ms (on the code before, the drive ran to the end).
TEST(Faults, BusReadingOffInsideTheWindowImplausibleWithin50ms) {
  const FaultResult r = run("bus_offset_low");
  EXPECT_EQ(r.fault_code, code(FaultCode::bus_implausible)) << r.fault_line;
  EXPECT_LE(r.latency_periods, 0.05 / kTs);
  EXPECT_NEAR(field(r, "v_bus_mV"), 27900, 1000) << "the snapshot holds the wrong reading (+- noise)";
  expect_common(r);
}
// Hole 9, a bus divider drifting: the reading falls 4000 counts/s from 0.6 s and passes 2/3 of the
// true 48 V (1032 counts down) at 0.858 s; bus_implausible within the plausibility budget (50 ms)
// of that crossing, not before it (the band is [2/3, 3/2]), long before the 10 V undervoltage.
TEST(Faults, BusReadingDriftingLowImplausibleWithin50msOfLeavingTheBand) {
  const FaultResult r = run("bus_drift_low");
  EXPECT_EQ(r.fault_code, code(FaultCode::bus_implausible)) << r.fault_line;
  constexpr double kCross_s = 1032.0 / 4000.0;  // from the injection
  EXPECT_GE(r.latency_periods, kCross_s / kTs);
  EXPECT_LE(r.latency_periods, (kCross_s + 0.05) / kTs);
  expect_common(r);
}
// Hole 8, the safe states at speed: the bus fault with the active short (scenario safe_state):
// gates off in the fault's period, then the three low switches closed (compare 0, gates on) to the
// end; the motor brakes on its short-circuit current (2.6 V / 4.3 ohm ~ 0.6 A at 1000 rpm, below
// the trip levels) instead of coasting.
TEST(Faults, BusSurgeWithTheActiveShortHoldsTheLowSideClosed) {
  const FaultResult r = run("bus_surge_active_short");
  EXPECT_EQ(r.fault_code, code(FaultCode::bus_overvoltage)) << r.fault_line;
  EXPECT_LE(r.latency_from_condition_periods, 2.0);
  const auto& regs = hal::host::regs();
  EXPECT_TRUE(regs.moe) << "gates on: the active short";
  EXPECT_EQ(regs.ccr_preload.a, 0U);
  EXPECT_EQ(regs.ccr_preload.b, 0U);
  EXPECT_EQ(regs.ccr_preload.c, 0U);
  EXPECT_TRUE(r.later_lines.empty()) << r.later_lines.front();
  expect_common(r);
}
// At 7500 rpm the active short would carry phi w / |R + j w L| = 3.7 A on this motor, above the
// software trip (1.76 A) and i_trip_A: the overcurrent while shorting ends it (gates off, noted
// as a later fault). That is why this board's file chooses safe_state = "gates_off".
TEST(Faults, ActiveShortAtOverspeedEndsOnItsOwnOvercurrent) {
  const FaultResult r = run("overspeed_active_short");
  EXPECT_EQ(r.fault_code, code(FaultCode::overspeed)) << r.fault_line;
  ASSERT_FALSE(r.later_lines.empty());
  EXPECT_NE(r.later_lines.front().find("code=" + std::to_string(code(FaultCode::overcurrent)) + " "), std::string::npos) << r.later_lines.front();
  EXPECT_FALSE(hal::host::regs().moe) << "all switches off after the short's overcurrent";
  EXPECT_LE(r.peak_over_trip, kPeakMaxOverTrip);
}
// Encoder faults (angle source true): a frozen reading leaves the speed estimate at zero and the
// speed loop saturated: the stall detector within 50 ms; one wrong reading is ridden through.
TEST(Faults, EncoderLossStallWithin50ms) {
  const FaultResult r = run("encoder_loss");
  EXPECT_EQ(r.fault_code, code(FaultCode::stall)) << r.fault_line;
  EXPECT_LE(r.latency_periods, 0.050 / kTs);
  expect_common(r);
}

// The [[fault]] keys are checked like every other scenario key (file:line:key).
TEST(FaultConfig, BadFaultEntriesNameFileLineAndKey) {
  const std::string base = scenario("open_phase_c");
  std::string text;
  {
    FILE* f = std::fopen(base.c_str(), "r");
    ASSERT_NE(f, nullptr);
    char buf[4096];
    const std::size_t n = std::fread(buf, 1, sizeof buf, f);
    std::fclose(f);
    text.assign(buf, n);
  }
  std::string head = text.substr(0, text.find("[[fault]]"));
  // the motor/board paths are relative to the scenario file: absolute for the copy in TempDir
  for (const std::string rel : {"../../motors/", "../../boards/"}) {
    const std::size_t at = head.find(rel);
    ASSERT_NE(at, std::string::npos);
    head.replace(at, rel.size(), std::string(HINF_SOURCE_DIR) + "/config/" + rel.substr(6));
  }
  auto load = [&](const std::string& fault) {
    const std::string& t = head;
    const std::string p = ::testing::TempDir() + "hinf_bad_fault.toml";
    FILE* f = std::fopen(p.c_str(), "w");
    std::fputs((t + "[[fault]]\n" + fault).c_str(), f);
    std::fclose(f);
    std::string msg;
    try {
      load_scenario(p);
    } catch (const ConfigError& e) {
      msg = e.what();
    }
    std::remove(p.c_str());
    return msg;
  };
  // the fourth line after [[fault]] (head ends with a newline)
  const std::string phaze_line = std::to_string(std::count(head.begin(), head.end(), '\n') + 5);
  EXPECT_NE(load("kind = \"open_phase\"\nt_s = 0.6\nphase = \"c\"\nphaze = 1\n").find(":" + phaze_line + ": key 'fault.phaze': unknown key"),
            std::string::npos);
  EXPECT_NE(load("kind = \"open_phase\"\nt_s = 0.6\n").find("key 'fault.phase': missing"), std::string::npos);
  EXPECT_NE(load("kind = \"melt\"\nt_s = 0.6\n").find("key 'fault.kind': unknown value 'melt'"), std::string::npos);
  EXPECT_NE(load("kind = \"bus_sag\"\nt_s = 0.6\nvalue_V = 50.0\n").find("key 'fault.value_V': a sag must go below"), std::string::npos);
  EXPECT_NE(load("kind = \"phase_short_to_bus\"\nt_s = 0.6\nphase = \"a\"\nrail = \"plus\"\nr_short_ohm = 5.0\n").find("key 'fault.r_short_ohm'"),
            std::string::npos);
  EXPECT_NE(load("kind = \"adc_stuck\"\nt_s = 0.6\nchannel = \"i_d\"\ncounts = 1\n").find("key 'fault.channel': unknown value"), std::string::npos);
  EXPECT_NE(load("kind = \"locked_rotor\"\nt_s = 9.0\n").find("key 'fault.t_s': must be before the end"), std::string::npos);
  EXPECT_NE(load("kind = \"table_corrupt\"\nt_s = 0.1\n").find("key 'fault.t_s': unknown key"), std::string::npos);
}

}  // namespace
}  // namespace hinf::sim
