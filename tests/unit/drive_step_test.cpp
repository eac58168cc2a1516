// The drive's period (firmware/drive/step.h) as a pure function: a Drive, the period's inputs
// and a power-stage port in, compare values and the period's record out. No HAL is linked into
// this test (the link would fail if the pipeline called one): the port is a recording fake.
#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "board/board_config.h"
#include "drive/drive.h"
#include "drive/laws.h"
#include "drive/modulator.h"
#include "drive/protections.h"
#include "drive/setpoint.h"
#include "drive/step.h"
#include "tables/robust_gains.h"
#include "units/per_unit.h"

namespace {

namespace drv = hinf::drive;
using drv::DriveState;
using drv::FaultCode;
using hinf::foc::Compare3;

// The power-stage port: records every command with the fault code published at that moment.
struct FakePower {
  explicit FakePower(const drv::Drive* drive, bool refuse_gates = false) : d(drive), refuse(refuse_gates) {}
  const drv::Drive* d;
  bool refuse;  // gates_on() refused (break latched)
  bool gates = false;
  bool tripped = false;  // the break latch
  std::vector<std::string> log;
  void note(const char* what) {
    log.push_back(std::string(what) + " fault=" + std::to_string(d != nullptr ? d->shared.fault.load() : 0));
  }
  void gates_off() {
    gates = false;
    note("off");
  }
  bool gates_on() {
    note(refuse ? "on refused" : "on");
    gates = !refuse;
    return !refuse;
  }
  bool break_latched() const { return tripped; }
  void break_clear() {
    tripped = false;
    note("break_clear");
  }
};

constexpr std::uint16_t kZero = static_cast<std::uint16_t>(hinf::board::current_zero_counts + 0.5);
constexpr std::uint16_t kArr = hinf::board::pwm_arr_ticks;

drv::Inputs nominal() {
  drv::Inputs in{};
  in.i_counts[0] = in.i_counts[1] = in.i_counts[2] = kZero;  // zero current
  in.v_bus_counts = hinf::pu::bus_counts(48.0);
  in.arr_ticks = kArr;
  return in;
}

bool same(const Compare3& a, const Compare3& b) { return a.a == b.a && a.b == b.b && a.c == b.c; }

// One period as the ISR glue runs it: step, (write), finish.
Compare3 period(drv::Drive& d, const drv::Inputs& in, FakePower& pw) {
  const Compare3 c = drv::step(d, in, pw);
  drv::finish(d, c, in.arr_ticks);
  return c;
}

void start(drv::Drive& d) {
  d.shared.ref_pending.store(drv::kSlotPaperRpm);
  d.shared.req_start.store(true);
}

TEST(DriveStep, IdleGivesTheZeroVectorAndCommandsNoGate) {
  drv::Drive d{};
  FakePower pw{&d};
  for (int k = 0; k < 10; ++k) EXPECT_TRUE(same(period(d, nominal(), pw), drv::zero_vector(kArr)));
  EXPECT_TRUE(pw.log.empty());
  EXPECT_EQ(d.isr.state, DriveState::idle);
  EXPECT_EQ(d.shared.n_published.load(), 0U) << "the period counter stands while idle";
}

TEST(DriveStep, StartCalibratesTheOffsetsThenAlignsThenRuns) {
  drv::Drive d{};
  FakePower pw{&d};
  drv::Inputs in = nominal();
  in.i_counts[1] = static_cast<std::uint16_t>(kZero + 40);  // 40 counts off: calibrated out
  start(d);
  period(d, in, pw);
  EXPECT_EQ(d.isr.state, DriveState::offset_cal);
  for (unsigned k = 1; k < (1U << drv::kOffsetLog2Periods) - 1U; ++k) {
    EXPECT_TRUE(same(period(d, in, pw), drv::zero_vector(kArr))) << "gates off during the calibration, period " << k;
  }
  EXPECT_TRUE(pw.log.empty());
  period(d, in, pw);  // the last calibration period: the gates go on, align follows
  ASSERT_EQ(pw.log.size(), 1U);
  EXPECT_EQ(pw.log[0], "on fault=0");
  EXPECT_EQ(d.isr.state, DriveState::align);
  EXPECT_EQ(d.isr.offset_pu[1], static_cast<hinf::fx::q31>(std::uint32_t{kZero + 40U} << hinf::pu::kAdcToQ31Shift));
  // align: the d current command ramps up, the record shows it, the compare values carry a voltage
  const Compare3 c = period(d, in, pw);
  EXPECT_FALSE(same(c, drv::zero_vector(kArr)));
  EXPECT_GT(d.record.control.i_cmd_pu, 0);
  EXPECT_EQ(d.record.measured.i_pu[1], 0) << "the calibrated offset removes the 40 counts";
  while (d.isr.state == DriveState::align) period(d, in, pw);
  EXPECT_EQ(d.isr.state, DriveState::run);
  EXPECT_EQ(d.isr.n, drv::kRunStartPeriod);
  EXPECT_EQ(d.shared.n_published.load(), drv::kRunStartPeriod) << "finish publishes the period counter";
  // RUN: the law stepped and was committed after the compare values, the sync inputs are filled
  const Compare3 c_run = drv::step(d, in, pw);
  EXPECT_TRUE(d.isr.law_stepped);
  drv::finish(d, c_run, in.arr_ticks);
  EXPECT_FALSE(d.isr.law_stepped);
  const drv::PeriodRecord::Control prev = d.record.control;
  period(d, in, pw);
  EXPECT_EQ(d.record.sync.v_prev_pu.d, prev.v_dq_pu.d) << "the monitor sees the voltage applied during the period";
  EXPECT_EQ(d.record.sync.v_prev_pu.q, prev.v_dq_pu.q);
  EXPECT_EQ(pw.log.size(), 1U) << "no gate command while running";
}

// Runs the start sequence into RUN (design pi, zero current).
void to_run(drv::Drive& d, FakePower& pw) {
  start(d);
  while (d.isr.state != DriveState::run) period(d, nominal(), pw);
  pw.log.clear();
}

TEST(DriveStep, OvercurrentTurnsTheGatesOffBeforeTheFaultIsPublished) {
  drv::Drive d{};
  FakePower pw{&d};
  to_run(d, pw);
  drv::Inputs in = nominal();
  in.i_counts[0] = static_cast<std::uint16_t>(kZero + 1900);  // +1.86 A, above 1.1 i_max = 1.76 A
  const std::uint32_t n = d.isr.n;
  const Compare3 c = period(d, in, pw);
  ASSERT_EQ(pw.log.size(), 1U);
  EXPECT_EQ(pw.log[0], "off fault=0") << "gates off first, the code after";
  EXPECT_EQ(d.isr.state, DriveState::fault);
  EXPECT_EQ(static_cast<FaultCode>(d.shared.fault.load()), FaultCode::overcurrent);
  EXPECT_TRUE(same(c, drv::zero_vector(kArr)));
  EXPECT_EQ(d.snap.i_pu[0], d.record.measured.i_pu[0]) << "the snapshot holds the current that tripped";
  EXPECT_GT(d.snap.i_pu[0], drv::kSwOvercurrent_pu);
  EXPECT_EQ(d.snap.state, static_cast<std::uint8_t>(DriveState::run));
  EXPECT_EQ(d.snap.n, n);
  EXPECT_EQ(d.record.control.v_dq_pu.q, 0) << "no control in fault";
  // nothing turns the gates on again in fault, and clear is taken only once requested
  for (int k = 0; k < 20; ++k) period(d, nominal(), pw);
  EXPECT_EQ(pw.log.size(), 1U);
  d.shared.req_clear.store(true);
  period(d, nominal(), pw);
  EXPECT_EQ(d.isr.state, DriveState::idle);
  EXPECT_EQ(d.shared.fault.load(), 0U);
  EXPECT_EQ(pw.log.back(), "break_clear fault=1") << "the latch is re-armed while the fault is still shown";
}

TEST(DriveStep, RefusedGatesFaultTheDrive) {
  drv::Drive d{};
  FakePower pw{&d, true};
  start(d);
  for (unsigned k = 0; k <= (1U << drv::kOffsetLog2Periods); ++k) period(d, nominal(), pw);
  EXPECT_EQ(d.isr.state, DriveState::fault);
  EXPECT_EQ(static_cast<FaultCode>(d.shared.fault.load()), FaultCode::gates_refused);
  EXPECT_FALSE(pw.gates);
  ASSERT_EQ(pw.log.size(), 2U);
  EXPECT_EQ(pw.log[0], "on refused fault=0");
  EXPECT_EQ(pw.log[1], "off fault=0");
}

TEST(DriveStep, StopTurnsTheGatesOffAtOnceThenIdles) {
  drv::Drive d{};
  FakePower pw{&d};
  to_run(d, pw);
  d.shared.req_stop.store(true);
  EXPECT_TRUE(same(period(d, nominal(), pw), drv::zero_vector(kArr)));
  ASSERT_EQ(pw.log.size(), 1U);
  EXPECT_EQ(pw.log[0], "off fault=0");
  EXPECT_EQ(d.isr.state, DriveState::stop);
  EXPECT_EQ(d.record.control.theta_q32, 0U) << "entering stop clears the record's control part";
  for (unsigned k = 1; k < drv::kStopPeriods; ++k) period(d, nominal(), pw);
  EXPECT_EQ(d.isr.state, DriveState::idle);
}

// The main loop's scheduling (drive/laws.h): a new buffer is published only when the scheduling
// point or the design's variant changes; the ISR keeps reading the same complete one otherwise.
TEST(DriveStep, GainsAreRescheduledOnlyWhenTheSchedulingPointChanges) {
  drv::Drive d{};
  drv::schedule_gains(d.gains, d.shared, drv::Design::paper);
  const std::uint8_t first = d.gains.paper.ready_index();
  const std::vector<std::int32_t> at0(d.gains.paper.latest(), d.gains.paper.latest() + hinf::ctl::kPaperPreparedEntries);
  drv::schedule_gains(d.gains, d.shared, drv::Design::paper);
  EXPECT_EQ(d.gains.paper.ready_index(), first) << "same i*, same design: nothing published";
  drv::schedule_gains(d.gains, d.shared, drv::Design::paper_without_hinf);
  EXPECT_NE(d.gains.paper.ready_index(), first) << "the variant changed: a new buffer";
  const std::int32_t* g = d.gains.paper.latest();
  EXPECT_EQ(g[hinf::ctl::kPaperPreparedEntries - 1U], 0) << "without the compensator the Ku rows are zero";
  EXPECT_NE(at0[hinf::ctl::kPaperPreparedEntries - 1U], 0);
  d.shared.i_ref_published_pu.store(hinf::pu::amps_pu(0.3));
  const std::uint8_t before = d.gains.paper.ready_index();
  drv::schedule_gains(d.gains, d.shared, drv::Design::paper_without_hinf);
  EXPECT_NE(d.gains.paper.ready_index(), before) << "i* moved: a new buffer";
  // robust schedules on omega*, into its own buffer
  const std::uint8_t paper_now = d.gains.paper.ready_index();
  drv::schedule_gains(d.gains, d.shared, drv::Design::robust);
  const std::uint8_t r0 = d.gains.robust.ready_index();
  drv::schedule_gains(d.gains, d.shared, drv::Design::robust);
  EXPECT_EQ(d.gains.robust.ready_index(), r0);
  d.shared.omega_ref_published_Q16.store(50 << 16);
  drv::schedule_gains(d.gains, d.shared, drv::Design::robust);
  EXPECT_NE(d.gains.robust.ready_index(), r0);
  EXPECT_EQ(d.gains.paper.ready_index(), paper_now);
  drv::schedule_gains(d.gains, d.shared, drv::Design::pi);  // no table: nothing
  EXPECT_EQ(d.gains.paper.ready_index(), paper_now);
}

// robust: omega* within 1/32 of the width of the grid interval at the published point keeps the
// published gains; one LSB beyond it publishes the table at the new omega* (exactly
// robust_schedule's). robust_adapt: every change of omega* publishes.
TEST(DriveStep, RobustGainsAreRescheduledBeyondAFractionOfTheGridInterval) {
  namespace T = hinf::tables::robust;
  drv::Drive d{};
  const std::int32_t w0 = 50 << 16;  // 50 rad/s
  d.shared.omega_ref_published_Q16.store(w0);
  drv::schedule_gains(d.gains, d.shared, drv::Design::robust);
  // the interval holding 50 rad/s in the table's own grid (2^-kGridShift rad/s)
  const std::int64_t x = std::int64_t{w0} << (T::kGridShift - 16);
  std::uint32_t k = 0;
  while (k + 2U < T::kGridPoints && T::kGridMantissa[k + 1U] <= x) ++k;
  const std::int64_t width_Q16 = (std::int64_t{T::kGridMantissa[k + 1U]} - T::kGridMantissa[k]) >> (T::kGridShift - 16);
  const std::int32_t step = d.gains.robust_at.step_Q16;
  EXPECT_EQ(step, width_Q16 >> drv::kScheduleStepLog2);
  ASSERT_GT(step, 0);
  const std::uint8_t r0 = d.gains.robust.ready_index();
  for (const std::int32_t dw : {1, step, -step}) {
    d.shared.omega_ref_published_Q16.store(w0 + dw);
    drv::schedule_gains(d.gains, d.shared, drv::Design::robust);
    EXPECT_EQ(d.gains.robust.ready_index(), r0) << "moved by " << dw << ", within the step " << step;
  }
  d.shared.omega_ref_published_Q16.store(w0 - step - 1);
  drv::schedule_gains(d.gains, d.shared, drv::Design::robust);
  EXPECT_NE(d.gains.robust.ready_index(), r0) << "one LSB beyond the step";
  std::int32_t expect[hinf::ctl::kRobustWorkWords];
  hinf::ctl::robust_schedule(w0 - step - 1, expect);
  for (std::uint16_t e = 0; e < hinf::ctl::kRobustWorkWords; ++e) EXPECT_EQ(d.gains.robust.latest()[e], expect[e]) << e;
  // robust_adapt: a change of one LSB publishes
  drv::schedule_gains(d.gains, d.shared, drv::Design::robust_adapt);
  const std::uint8_t a0 = d.gains.adapt.ready_index();
  d.shared.omega_ref_published_Q16.store(w0 - step);
  drv::schedule_gains(d.gains, d.shared, drv::Design::robust_adapt);
  EXPECT_NE(d.gains.adapt.ready_index(), a0);
}

// Two drives stepped interleaved give exactly what each gives alone: the period depends on its
// Drive, its inputs and the port's answers only (no hidden state shared between drives).
TEST(DriveStep, IsAFunctionOfItsDriveAndInputsOnly) {
  const auto inputs = [](int which, std::uint32_t k) {
    drv::Inputs in = nominal();
    // a rotating current (0.2 A) and, for the encoder drive, a turning angle
    const std::int32_t a = static_cast<std::int32_t>((k * 37U + static_cast<std::uint32_t>(which) * 11U) % 400U) - 200;
    in.i_counts[0] = static_cast<std::uint16_t>(kZero + a);
    in.i_counts[1] = static_cast<std::uint16_t>(kZero - a / 2);
    in.i_counts[2] = static_cast<std::uint16_t>(kZero - a / 2);
    in.sensor_q32 = which == 0 ? k * 2000000U : 0U;
    return in;
  };
  const auto setup = [](drv::Drive& d, int which) {
    d.cfg.design = which == 0 ? drv::Design::pi : drv::Design::robust;
    d.cfg.angle = which == 0 ? drv::AngleSource::sensor : drv::AngleSource::estimated;
    drv::schedule_gains(d.gains, d.shared, drv::Design::robust);
    start(d);
  };
  constexpr std::uint32_t kPeriods = drv::kRunStartPeriod + 2000U;
  std::vector<Compare3> alone[2];
  for (int w = 0; w < 2; ++w) {
    drv::Drive d{};
    FakePower pw{&d};
    setup(d, w);
    for (std::uint32_t k = 0; k < kPeriods; ++k) alone[w].push_back(period(d, inputs(w, k), pw));
    EXPECT_EQ(d.isr.state, DriveState::run);
  }
  drv::Drive d0{}, d1{};
  FakePower p0{&d0}, p1{&d1};
  setup(d0, 0);
  setup(d1, 1);
  for (std::uint32_t k = 0; k < kPeriods; ++k) {
    ASSERT_TRUE(same(period(d0, inputs(0, k), p0), alone[0][k])) << "pi drive, period " << k;
    ASSERT_TRUE(same(period(d1, inputs(1, k), p1), alone[1][k])) << "robust drive, period " << k;
  }
  // and the two designs did differ (the comparison above can fail)
  EXPECT_FALSE(same(alone[0][kPeriods - 1U], alone[1][kPeriods - 1U]));
}

TEST(DriveStep, TheReferenceComputedAheadIsTheIsrsOwnAndAStaleOneIsNotUsed) {
  const auto setup = [](drv::Drive& d) {
    d.cfg.design = drv::Design::robust;
    d.cfg.angle = drv::AngleSource::estimated;
    drv::schedule_gains(d.gains, d.shared, drv::Design::robust);
    start(d);
  };
  drv::Drive own{}, ahead{};
  FakePower p0{&own}, p1{&ahead};
  setup(own);
  setup(ahead);
  // into RUN and past the reference's first change (0.5 s): the main loop's pass after every period
  std::uint32_t hits = 0U;
  for (std::uint32_t k = 0; k < drv::kRunStartPeriod + 6000U; ++k) {
    drv::ref_ahead(ahead);
    if (ahead.isr.state == DriveState::run && ahead.shared.ref_ahead.tag.load() == ahead.shared.isr_calls.load()) ++hits;
    ASSERT_TRUE(same(period(own, nominal(), p0), period(ahead, nominal(), p1))) << "period " << k;
    ASSERT_EQ(own.record.control.w_ref_Q16, ahead.record.control.w_ref_Q16) << "period " << k;
    ASSERT_EQ(own.record.control.i_ref_pu, ahead.record.control.i_ref_pu) << "period " << k;
  }
  EXPECT_EQ(hits, 6000U) << "every RUN period found a valid sample";
  EXPECT_NE(ahead.record.control.w_ref_Q16, 0) << "the reference moved";
  // a valid sample is what the ISR uses (so the comparison above can fail) ...
  drv::ref_ahead(ahead);
  ahead.shared.ref_ahead.ref.omega_Q16_radps += 1000;
  const std::int32_t marked = ahead.shared.ref_ahead.ref.omega_Q16_radps;
  period(ahead, nominal(), p1);
  EXPECT_EQ(ahead.record.control.w_ref_Q16, marked);
  // ... and one computed before another ISR call is not: the ISR's own value
  drv::ref_ahead(ahead);
  ahead.shared.ref_ahead.ref.omega_Q16_radps += 1000;
  ahead.shared.isr_calls.store(ahead.shared.isr_calls.load() + 1U);  // an ISR call came in between
  period(ahead, nominal(), p1);
  period(own, nominal(), p0);
  period(own, nominal(), p0);
  EXPECT_EQ(ahead.record.control.w_ref_Q16, own.record.control.w_ref_Q16);
}

}  // namespace
