// The firmware application on a fake HAL (tests/unit/fake_hal.*): drive state machine
// transitions, faults from every state with the gates off BEFORE the fault is reported, the
// offset calibration, the command protocol, and a run-time speed command.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "app/app_state.h"
#include "app/protect.h"
#include "units/per_unit.h"
#include "fake_hal.h"
#include "hal/hal.h"

namespace {

using hinf::app::DriveState;
using hinf::app::FaultCode;
using fake_hal::Ev;
namespace app = hinf::app;

DriveState state() { return static_cast<DriveState>(app::app().drive.shared.state_published.load()); }

void isr(int n = 1) {
  for (int k = 0; k < n; ++k) {
    hinf::app::isr_adc_eoc();
    fake_hal::isr_done();
  }
}
std::vector<std::string> cmd(const std::string& line) {
  fake_hal::send(line);
  hinf::app::background();
  return fake_hal::take_lines();
}

class App : public ::testing::Test {
 protected:
  void SetUp() override {
    fake_hal::reset();
    hinf::app::init();
    fake_hal::take_lines();
  }
  // idle -> offset_cal -> align -> run with a zero reference (ref zero).
  void go_to(DriveState target) {
    if (target == DriveState::idle) return;
    ASSERT_EQ(cmd("ref zero").at(0), "ok ref zero");
    ASSERT_EQ(cmd("run").at(0), "ok run");
    isr();
    ASSERT_EQ(state(), DriveState::offset_cal);
    if (target == DriveState::offset_cal) return;
    isr(1 << hinf::drive::kOffsetLog2Periods);
    ASSERT_EQ(state(), DriveState::align);
    if (target == DriveState::align) return;
    isr(static_cast<int>(hinf::drive::kRunStartPeriod));
    ASSERT_EQ(state(), DriveState::run);
    if (target == DriveState::run) return;
    ASSERT_EQ(cmd("stop").at(0), "ok stop");
    isr();
    ASSERT_EQ(state(), DriveState::stop);
  }
};

// Hardware without a position sensor (both STM32 boards): the drive boots with the sensorless
// design, and the encoder design and angle source are refused with a message, so `run` never
// drives the motor on an angle the hardware cannot read (before: the boards booted in pi with the
// angle source `true`, and position_sensor_q32() returns 0 there).
TEST_F(App, WithoutAPositionSensorTheDriveIsSensorlessAndRefusesTheEncoder) {
  fake_hal::reset();
  fake_hal::s().has_position_sensor = false;
  hinf::app::init();
  fake_hal::take_lines();
  EXPECT_EQ(cmd("id").at(0).rfind("ok id hinf-fw robust angle estimated", 0), 0U) << cmd("id").at(0);
  EXPECT_EQ(cmd("design pi").at(0), "err design pi: needs a position sensor, and this hardware has none (use robust)");
  EXPECT_EQ(cmd("design paper").at(0), "ok design paper angle estimated");
  EXPECT_EQ(cmd("angle true").at(0), "err angle true: this hardware has no position sensor");
  EXPECT_EQ(cmd("design robust").at(0), "ok design robust angle estimated");
  // with the sensor (the emulator), the power-on design stays the encoder drive
  SetUp();
  EXPECT_EQ(cmd("id").at(0).rfind("ok id hinf-fw pi angle true", 0), 0U) << cmd("id").at(0);
  EXPECT_EQ(cmd("design pi").at(0), "ok design pi angle true");
}

// Issue 14, hole 7: a speed beyond the parameter speed_max, at most and by default the board's
// protection.speed_max_rpm (6000 rpm = 628.3 rad/s), is refused with a message and changes nothing
// (before: 100 000 rpm was accepted and ended as a wrong stall).
TEST_F(App, SpeedCommandsAboveTheBoardLimitAreRefused) {
  const std::string err = "err speed: |speed| above speed_max = 628.3 rad/s ('set speed_max ...')";
  EXPECT_EQ(cmd("speed rpm 100000").at(0), err);
  EXPECT_EQ(cmd("speed rpm -20000").at(0), err);
  EXPECT_EQ(cmd("speed rad_s 700").at(0), err);  // 6685 rpm
  EXPECT_EQ(cmd("ref constant rpm 6001").at(0), "err ref constant: |speed| above speed_max = 628.3 rad/s ('set speed_max ...')");
  EXPECT_EQ(cmd("speed rpm 5999").at(0), "ok speed");  // (the parameter holds 0.1 rad/s: 628.3 < 6000 rpm)
  EXPECT_EQ(cmd("speed rpm -5999").at(0), "ok speed");
  EXPECT_EQ(cmd("ref constant rpm 1000").at(0).rfind("ok ref constant", 0), 0U);
  // the paper's profile (31) peaks at 1500 (rpm, or rad/s = 14 324 rpm): scaled beyond 6000 rpm, refused
  EXPECT_EQ(cmd("ref paper31 rpm 3.9").at(0), "ok ref paper31 rpm");
  EXPECT_EQ(cmd("ref paper31 rpm -4.5").at(0), "err ref paper31: |speed| above speed_max = 628.3 rad/s ('set speed_max ...')");
  EXPECT_EQ(cmd("ref paper31 rad_s 0.4").at(0), "ok ref paper31 rad_s");
  EXPECT_EQ(cmd("ref paper31 rad_s 1").at(0).rfind("err ref paper31: |speed| above speed_max", 0), 0U);
  // the parameter cannot raise it above the board's
  EXPECT_EQ(cmd("set speed_max 700").at(0).rfind("err set", 0), 0U);
}

// Hole 1: `run` on a board without a hardware overcurrent path is refused unless its file says
// otherwise (the compiled-in boards have one: the rule is tested on its function).
TEST(StartRefusal, NoHardwareOvercurrentPathRefusesUnlessAllowed) {
  EXPECT_EQ(app::protect_start_refusal(true, false), nullptr);
  EXPECT_EQ(app::protect_start_refusal(true, true), nullptr);
  EXPECT_EQ(app::protect_start_refusal(false, true), nullptr);
  const char* why = app::protect_start_refusal(false, false);
  ASSERT_NE(why, nullptr);
  EXPECT_NE(std::string(why).find("protection.run_without_hardware_overcurrent = true"), std::string::npos) << why;
}

TEST_F(App, StartSequenceIdleOffsetAlignRun) {
  EXPECT_EQ(state(), DriveState::idle);
  isr(10);
  EXPECT_FALSE(fake_hal::s().gates);
  go_to(DriveState::offset_cal);
  const long cal_start = static_cast<long>(fake_hal::s().events.size());
  isr((1 << hinf::drive::kOffsetLog2Periods) - 2);
  EXPECT_EQ(state(), DriveState::offset_cal);
  EXPECT_EQ(fake_hal::find(Ev::gates_enable, cal_start), -1) << "gates stay off during the offset calibration";
  isr();
  EXPECT_EQ(state(), DriveState::align);
  EXPECT_TRUE(fake_hal::s().gates);
  // align lasts until 0.3 s after `run`: the law's first period is n = 6000 (period 6001)
  isr(static_cast<int>(hinf::drive::kRunStartPeriod) - (1 << hinf::drive::kOffsetLog2Periods) - 1);
  EXPECT_EQ(state(), DriveState::align);
  isr();
  EXPECT_EQ(state(), DriveState::run);
  EXPECT_EQ(app::app().drive.isr.n, hinf::drive::kRunStartPeriod);
  EXPECT_EQ(fake_hal::probe(hinf::hal::Probe::drive_state), static_cast<int>(DriveState::run));
}

TEST_F(App, AlignRampsTheDCurrentCommandTo1AIn50ms) {
  go_to(DriveState::align);
  isr(static_cast<int>(hinf::drive::kAlignRampPeriods) / 2);
  const double half = fake_hal::probe(hinf::hal::Probe::user0) * 1e-6;
  isr(static_cast<int>(hinf::drive::kAlignRampPeriods));
  const double full = fake_hal::probe(hinf::hal::Probe::user0) * 1e-6;
  EXPECT_NEAR(half, 0.5, 0.01);  // linear ramp (one period = 1 mA)
  EXPECT_NEAR(full, 1.0, 1e-4);  // held at 1 A (rounding of the per-period step)
}

TEST_F(App, OffsetCalibrationMeasuresAndRejects) {
  fake_hal::s().adc.i_b_counts = 2048 + 57;  // 57 counts off: accepted and calibrated out
  go_to(DriveState::align);
  EXPECT_EQ(app::app().drive.isr.offset_pu[1], static_cast<hinf::fx::q31>((2048 + 57) << hinf::pu::kAdcToQ31Shift));
  // out of range: 250 counts (> 200) -> fault, gates never enabled
  SetUp();
  fake_hal::s().adc.i_c_counts = 2048 - 250;
  go_to(DriveState::offset_cal);
  isr(1 << hinf::drive::kOffsetLog2Periods);
  EXPECT_EQ(state(), DriveState::fault);
  EXPECT_EQ(static_cast<FaultCode>(app::app().drive.shared.fault.load()), FaultCode::offset_out_of_range);
  EXPECT_EQ(fake_hal::find(Ev::gates_enable), -1);
  hinf::app::background();
  const auto lines = fake_hal::take_lines();
  ASSERT_FALSE(lines.empty());
  // "fault <text>; code=<n> detail=<d> snapshot ..." (app/protect.h); detail = deviation in counts
  EXPECT_EQ(lines[0].rfind("fault current offset out of range; code=4 detail=-250 snapshot state=offset_cal", 0), 0U) << lines[0];
}

struct Injection {
  const char* name;
  FaultCode expect;
  void (*apply)();
};
const Injection kInjections[] = {
    {"overcurrent", FaultCode::overcurrent, [] { fake_hal::s().adc.i_a_counts = 2048 + 1900; }},  // +1.86 A
    {"overcurrent negative", FaultCode::overcurrent, [] { fake_hal::s().adc.i_c_counts = 2048 - 1900; }},
    {"bus overvoltage", FaultCode::bus_overvoltage, [] { fake_hal::s().adc.v_bus_counts = 3500; }},  // 54 V
    {"break", FaultCode::break_input, [] { fake_hal::s().break_latched = true; }},
};

// Fault from every state; the gates are off BEFORE the fault is visible (state probe, report).
TEST_F(App, FaultFromEveryStateGatesOffFirst) {
  const DriveState states[] = {DriveState::idle, DriveState::offset_cal, DriveState::align, DriveState::run, DriveState::stop};
  for (const Injection& inj : kInjections) {
    for (DriveState st : states) {
      SetUp();
      go_to(st);
      ASSERT_EQ(state(), st);
      const long before = static_cast<long>(fake_hal::s().events.size());
      inj.apply();
      isr();
      hinf::app::background();
      SCOPED_TRACE(std::string(inj.name) + " in state " + hinf::drive::state_text(st));
      EXPECT_EQ(state(), DriveState::fault);
      EXPECT_EQ(static_cast<FaultCode>(app::app().drive.shared.fault.load()), inj.expect);
      EXPECT_FALSE(fake_hal::s().gates);
      const long off = fake_hal::find(Ev::gates_disable, before);
      const long shown = fake_hal::find(Ev::probe_state, before, static_cast<int>(DriveState::fault));
      const long said = fake_hal::find(Ev::stream_write, before, -1, "fault ");
      ASSERT_GE(off, 0);
      ASSERT_GE(shown, 0);
      ASSERT_GE(said, 0);
      EXPECT_LT(off, shown);
      EXPECT_LT(off, said);
      EXPECT_EQ(fake_hal::s().events[said].text.rfind(std::string("fault ") + hinf::drive::fault_text(inj.expect) + "; code=", 0), 0U)
          << fake_hal::s().events[said].text;
      fake_hal::take_lines();
      // no gate is enabled again while in fault, whatever happens
      isr(50);
      EXPECT_EQ(fake_hal::find(Ev::gates_enable, off), -1);
      EXPECT_EQ(cmd("run").at(0), "err run: drive is fault (send 'clear')");
    }
  }
}

TEST_F(App, UndervoltageOnlyWhileActive) {
  fake_hal::s().adc.v_bus_counts = 300;  // 4.6 V: no supply yet
  isr(20);
  EXPECT_EQ(state(), DriveState::idle) << "a missing bus in idle is not a fault";
  EXPECT_EQ(cmd("run").at(0), "ok run");
  isr();
  EXPECT_EQ(state(), DriveState::fault) << "starting without a bus is";
  EXPECT_EQ(static_cast<FaultCode>(app::app().drive.shared.fault.load()), FaultCode::bus_undervoltage);
  for (DriveState st : {DriveState::offset_cal, DriveState::align, DriveState::run}) {
    SetUp();
    go_to(st);
    const long before = static_cast<long>(fake_hal::s().events.size());
    fake_hal::s().adc.v_bus_counts = 600;  // 9.3 V < 10 V
    isr();
    EXPECT_EQ(state(), DriveState::fault) << hinf::drive::state_text(st);
    EXPECT_LT(fake_hal::find(Ev::gates_disable, before), fake_hal::find(Ev::probe_state, before, 5));
  }
}

TEST_F(App, StopThenIdleAndClearAfterFault) {
  go_to(DriveState::run);
  EXPECT_TRUE(fake_hal::s().gates);
  EXPECT_EQ(cmd("stop").at(0), "ok stop");
  isr();
  EXPECT_FALSE(fake_hal::s().gates);
  EXPECT_EQ(state(), DriveState::stop);
  isr(static_cast<int>(hinf::drive::kStopPeriods));
  EXPECT_EQ(state(), DriveState::idle);
  // fault, clear, run again
  fake_hal::s().break_latched = true;
  isr();
  EXPECT_EQ(state(), DriveState::fault);
  EXPECT_EQ(cmd("clear").at(0), "ok clear");
  isr();
  EXPECT_EQ(state(), DriveState::idle);
  EXPECT_FALSE(fake_hal::s().break_latched);
  go_to(DriveState::run);
  EXPECT_EQ(state(), DriveState::run);
}

TEST_F(App, CommandsAndErrors) {
  EXPECT_EQ(cmd("id").at(0).rfind("ok id hinf-fw pi", 0), 0U);
  EXPECT_EQ(cmd("motor 4.3 0.00359 0.0245 1 1.1e-06 0.000157 0.03675").at(0).rfind("ok motor", 0), 0U);
  EXPECT_EQ(cmd("motor 4.3 0.359 0.0245 1 1.1e-06 0.000157 0.03675").at(0).rfind("err motor: L_H differs", 0), 0U);
  EXPECT_EQ(cmd("motor 4.3 0.00359").at(0).rfind("err motor: expected 7 values", 0), 0U);
  // designs and the angle sources each supports (pi: encoder only; robust: sensorless only)
  EXPECT_EQ(cmd("design robust").at(0), "ok design robust angle estimated");
  EXPECT_EQ(cmd("angle true").at(0).rfind("err angle true: design robust is sensorless", 0), 0U);
  EXPECT_EQ(cmd("design paper").at(0), "ok design paper angle estimated");
  EXPECT_EQ(cmd("angle true").at(0), "ok angle true");
  EXPECT_EQ(cmd("design pi").at(0), "ok design pi angle true");
  EXPECT_EQ(cmd("angle estimated").at(0).rfind("err angle estimated: design pi has no angle estimator", 0), 0U);
  EXPECT_EQ(cmd("design foo").at(0).rfind("err design foo: unknown", 0), 0U);
  EXPECT_EQ(cmd("angle sideways").at(0).rfind("err angle sideways: expected", 0), 0U);
  EXPECT_EQ(cmd("angle true").at(0), "ok angle true");
  EXPECT_EQ(cmd("deadtime_comp off").at(0), "ok deadtime_comp off");
  EXPECT_EQ(cmd("deadtime_comp maybe").at(0), "err deadtime_comp: expected on|off");
  EXPECT_EQ(cmd("deadtime_comp").at(0), "err deadtime_comp: expected on|off");
  EXPECT_EQ(cmd("deadtime_comp on").at(0), "ok deadtime_comp on");
  EXPECT_EQ(cmd("deadzone_comp 0.25").at(0), "ok deadzone_comp 250 mV");
  EXPECT_EQ(cmd("deadzone_comp 0").at(0), "ok deadzone_comp 0 mV");
  for (const char* bad : {"deadzone_comp -0.1", "deadzone_comp 2.5", "deadzone_comp x", "deadzone_comp"})
    EXPECT_EQ(cmd(bad).at(0), "err deadzone_comp: expected a voltage in V, 0 (off) .. 2") << bad;
  EXPECT_EQ(cmd("ref paper31 rpm 1").at(0), "ok ref paper31 rpm");
  EXPECT_EQ(cmd("ref paper31 furlongs").at(0).rfind("err ref: expected", 0), 0U);
  EXPECT_EQ(cmd("ref paper31 rpm x1").at(0).rfind("err ref: scale 'x1'", 0), 0U);
  EXPECT_EQ(cmd("ref constant rpm 1500").at(0), "ok ref constant 157080 mrad/s");  // 1500 rpm = 157.080 rad/s
  EXPECT_EQ(cmd("ref constant rad_s 2.5e1").at(0), "ok ref constant 25000 mrad/s");
  EXPECT_EQ(cmd("ref constant rad_s 1e6").at(0).rfind("err ref constant", 0), 0U);
  EXPECT_EQ(cmd("limits 500 2e4").at(0), "ok limits");
  EXPECT_EQ(cmd("limits -5 2e4").at(0).rfind("err limits", 0), 0U);
  EXPECT_EQ(cmd("bogus").at(0), "err unknown command 'bogus'");
  EXPECT_EQ(cmd(std::string(200, 'x')).at(0).rfind("err line too long", 0), 0U);
  go_to(DriveState::run);
  EXPECT_EQ(cmd("ref zero").at(0), "err ref: drive is run; send 'stop' first");
  EXPECT_EQ(cmd("status").at(0), "ok status run fault none");
}

// The open-phase detector decides over 1/3 electrical turn of the frame. A frame that dithers
// about one angle (a sensorless estimate near standstill, speed reversal) does not turn: with one
// phase current near zero it must not trip. The same currents with the frame really turning
// (one third of a turn, one way) do trip it.
TEST_F(App, OpenPhaseNeedsNetFrameRotationNotDither) {
  go_to(DriveState::run);
  // a current vector perpendicular to phase c: +0.3 A in a, -0.3 A in b, 0 in c (counts, 1 mA)
  auto hold = [] {
    fake_hal::s().adc.i_a_counts = 2048 + 293;
    fake_hal::s().adc.i_b_counts = 2048 - 293;
    fake_hal::s().adc.i_c_counts = 2048;
  };
  const std::uint32_t base = fake_hal::s().theta_q32;
  const std::uint32_t step = 0x02000000U;  // 2.8 deg per period, back and forth
  for (int k = 0; k < 4000; ++k) {           // 0.2 s: the sum of |d theta| is 31 turns
    hold();
    fake_hal::s().theta_q32 = base + ((k & 1) ? step : 0U);
    isr();
    hinf::app::background();
  }
  EXPECT_EQ(static_cast<FaultCode>(app::app().drive.shared.fault.load()), FaultCode::none);
  EXPECT_EQ(state(), DriveState::run);
  for (int k = 0; k < 200 && state() == DriveState::run; ++k) {  // 1/3 turn takes 11 periods
    hold();
    fake_hal::s().theta_q32 += step;
    isr();
    hinf::app::background();
  }
  EXPECT_EQ(static_cast<FaultCode>(app::app().drive.shared.fault.load()), FaultCode::open_phase);
}

TEST_F(App, SpeedCommandWhileRunningIsFollowedWithinLimits) {
  ASSERT_EQ(cmd("limits 500 20000").at(0), "ok limits");
  go_to(DriveState::run);
  ASSERT_EQ(cmd("speed rad_s 50").at(0), "ok speed");
  double w_prev = 0, a_max = 0, w_last = 0;
  // The fake encoder follows the reference (a rotor that moves), else the stall protection
  // (app/protect.h) rightly stops a drive whose rotor never turns.
  auto follow = [] {
    const double w = fake_hal::probe(hinf::hal::Probe::omega_ref_mrad_s) * 1e-3;
    fake_hal::s().theta_q32 += static_cast<std::uint32_t>(static_cast<std::int64_t>(std::llround(w / 20000.0 / (2 * M_PI) * 4294967296.0)));
  };
  for (int k = 0; k < 4000; ++k) {  // 0.2 s: the move takes 50/500 + 1.5*500/2e4 = 0.1375 s
    follow();
    isr();
    hinf::app::background();
    w_last = fake_hal::probe(hinf::hal::Probe::omega_ref_mrad_s) * 1e-3;
    a_max = std::max(a_max, std::fabs(w_last - w_prev) * 20000.0);
    w_prev = w_last;
  }
  EXPECT_NEAR(w_last, 50.0, 1e-3);
  EXPECT_LE(a_max, 500.0 + 1.0);  // + mrad/s probe quantisation per period (1e-3 * 2e4 / 2)
  // a second command from the reached speed
  ASSERT_EQ(cmd("speed rpm -300").at(0), "ok speed");
  for (int k = 0; k < 8000; ++k) {
    follow();
    isr();
    hinf::app::background();
  }
  EXPECT_NEAR(fake_hal::probe(hinf::hal::Probe::omega_ref_mrad_s) * 1e-3, -300 * 2 * M_PI / 60, 1e-3);
}

}  // namespace

// ---- protections (app/protect.h) ----

// `clear` only when the cause is gone: the bus must be back inside its window by the 2 V
// hysteresis, not merely above the trip level.
TEST_F(App, ClearOnlyWhenTheBusIsBackInsideItsWindowWithHysteresis) {
  go_to(DriveState::run);
  fake_hal::s().adc.v_bus_counts = hinf::pu::bus_counts(9.0);
  isr();
  hinf::app::background();
  ASSERT_EQ(state(), DriveState::fault);
  fake_hal::take_lines();
  fake_hal::s().adc.v_bus_counts = hinf::pu::bus_counts(11.0);  // above v_bus_min = 10 V, below 10 + 2 V
  isr();
  EXPECT_EQ(cmd("clear").at(0), "err clear: bus voltage still below v_bus_min + 2 V");
  isr();
  EXPECT_EQ(state(), DriveState::fault);
  fake_hal::s().adc.v_bus_counts = hinf::pu::bus_counts(12.5);
  isr();
  EXPECT_EQ(cmd("clear").at(0), "ok clear");
  isr();
  EXPECT_EQ(state(), DriveState::idle);
  // overvoltage likewise: 51 V is below the 52 V trip but inside the hysteresis
  go_to(DriveState::run);
  fake_hal::s().adc.v_bus_counts = hinf::pu::bus_counts(53.0);
  isr();
  ASSERT_EQ(state(), DriveState::fault);
  fake_hal::s().adc.v_bus_counts = hinf::pu::bus_counts(51.0);
  isr();
  EXPECT_EQ(cmd("clear").at(0), "err clear: bus voltage still above v_bus_max - 2 V");
  fake_hal::s().adc.v_bus_counts = hinf::pu::bus_counts(49.0);
  isr();
  EXPECT_EQ(cmd("clear").at(0), "ok clear");
}

// The snapshot holds the values of the period that tripped, not later ones.
TEST_F(App, SnapshotHoldsTheValuesAtDetection) {
  go_to(DriveState::run);
  fake_hal::s().adc.i_a_counts = 2048 + 1900;  // ~1.86 A > 1.76 A
  isr();
  ASSERT_EQ(state(), DriveState::fault);
  fake_hal::s().adc.i_a_counts = 2048;  // the current is gone afterwards
  fake_hal::s().adc.v_bus_counts = hinf::pu::bus_counts(30.0);
  isr(10);
  hinf::app::background();
  const auto lines = fake_hal::take_lines();
  ASSERT_FALSE(lines.empty());
  const std::string& l = lines[0];
  EXPECT_EQ(l.rfind("fault overcurrent (software); code=1 detail=0 snapshot state=run n=", 0), 0U) << l;
  const long i_a = std::atol(l.c_str() + l.find("i_a_mA=") + 7), v = std::atol(l.c_str() + l.find("v_bus_mV=") + 9);
  EXPECT_NEAR(i_a, 1900 * 4001.0 / 4096.0, 2.0) << l;  // 1900 counts of 0.977 mA (+-2 mA: offset rounding)
  EXPECT_NEAR(v, 2955 * 63460.0 / 4096.0, 30.0) << l;   // the 48 V of the tripping period, not 30 V
}

// A corrupted gain table (the injection hook flips a header bit of the copy the boot check
// verifies): fault at init, the drive refuses to run, `clear` refused while the table fails.
TEST(AppBoot, CorruptedTableRefusesToRun) {
  fake_hal::reset();
  fake_hal::send("inject table_bitflip 3 7");
  hinf::app::init();
  EXPECT_EQ(state(), DriveState::fault);
  EXPECT_EQ(static_cast<FaultCode>(app::app().drive.shared.fault.load()), FaultCode::table_check);
  hinf::app::background();
  auto lines = fake_hal::take_lines();
  ASSERT_GE(lines.size(), 3U);
  EXPECT_EQ(lines[0], "params: no valid saved parameters (copy 0 erased, copy 1 erased); defaults in force");
  lines.erase(lines.begin());
  EXPECT_EQ(lines[0], "ok inject table_bitflip 3 7");
  EXPECT_EQ(lines[1].rfind("fault gain table check failed; code=9 detail=9 (CRC mismatch) snapshot state=idle", 0), 0U) << lines[1];
  EXPECT_EQ(cmd("clear").at(0), "err clear: gain table still fails its check");
  EXPECT_EQ(cmd("run").at(0), "err run: drive is fault (send 'clear')");
  isr(100);
  EXPECT_EQ(fake_hal::find(Ev::gates_enable), -1);
  EXPECT_EQ(cmd("inject table_bitflip 3 7").at(0).rfind("err inject: the boot check already ran", 0), 0U);
  // without the injection the same table passes
  fake_hal::reset();
  hinf::app::init();
  EXPECT_EQ(state(), DriveState::idle);
}

// Keep-alive: any command line restarts the timer; silence beyond it while active is a fault.
TEST_F(App, KeepaliveTimeoutOnlyWithoutCommands) {
  EXPECT_EQ(cmd("keepalive 5").at(0), "ok keepalive 5 ms");
  EXPECT_EQ(cmd("keepalive 70000").at(0).rfind("err keepalive", 0), 0U);
  ASSERT_EQ(cmd("ref zero").at(0), "ok ref zero");
  ASSERT_EQ(cmd("run").at(0), "ok run");
  for (int k = 0; k < 2000; ++k) {  // 100 ms with a ping every 2.5 ms: no fault
    isr();
    if (k % 50 == 0) fake_hal::send("ping");
    hinf::app::background();
  }
  EXPECT_NE(state(), DriveState::fault);
  int periods = 0;
  while (state() != DriveState::fault && periods < 1000) {
    isr();
    hinf::app::background();
    ++periods;
  }
  EXPECT_EQ(static_cast<FaultCode>(app::app().drive.shared.fault.load()), FaultCode::command_timeout);
  // 5 ms = 100 periods after the last ping (sent 49 periods before the silence began) + 2
  EXPECT_GE(periods, 100 - 50);
  EXPECT_LE(periods, 100 + 2);
  EXPECT_GT(fake_hal::s().watchdog_kicks, 0) << "the main loop kicks the watchdog";
}
