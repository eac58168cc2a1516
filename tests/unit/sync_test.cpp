// The voltage-equation monitor (firmware/app/sync.h EmfMonitor) on synthetic steady states: the
// voltage the motor equation gives for a frame angle error delta and a bus reading off by k, and
// the cases that must (not) trip, and with which verdict.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "units/per_unit.h"
#include "app/sync.h"

namespace {

using namespace hinf;
constexpr double kR = 4.3, kL = 3.59e-3, kPhi = 0.0245;
constexpr app::SyncCoefs kC = app::make_sync_coefs(kR, kL, kPhi, hinf::pu::kIBase_A, hinf::pu::kVBase_V, 60.0);
static_assert(kC.ok, "coefficients");

fx::q31 amps(double a) { return static_cast<fx::q31>(std::lround(a / hinf::pu::kIBase_A * 2147483648.0)); }
fx::q31 volts(double v) { return static_cast<fx::q31>(std::lround(v / hinf::pu::kVBase_V * 2147483648.0)); }

// Steady state in a frame with angle error delta at electrical speed w: v = R i + j w L i + e,
// e = phi w (-sin delta, cos delta), sensorless. Returns the number of periods until a trip (or
// -1); the trip must be the frame test's. stride: the tests run on every stride-th period
// (sync_background's kSyncStridePeriods), the filters on every one.
int periods_to_trip(double w, double delta, double i_d, double i_q, double emf_scale, int max_periods, int stride = 1) {
  app::EmfMonitor m;
  const bool frame_known = false;  // sensorless
  const double ed = -kPhi * w * emf_scale * std::sin(delta), eq = kPhi * w * emf_scale * std::cos(delta);
  const double vd = kR * i_d - w * kL * i_q + ed, vq = kR * i_q + w * kL * i_d + eq;
  const auto w_q16 = static_cast<std::int32_t>(std::lround(w * 65536.0));
  for (int k = 0; k < max_periods; ++k) {
    const foc::DQ v_dq{volts(vd), volts(vq)}, i_dq{amps(i_d), amps(i_q)};
    app::EmfVerdict v = app::EmfVerdict::ok;
    if (stride == 1) {
      v = m.step(v_dq, i_dq, w_q16, kC, frame_known);
    } else {
      m.filter_record(v_dq, i_dq);
      if ((k + 1) % stride == 0) v = m.judge(w_q16, kC, frame_known, static_cast<std::uint32_t>(stride));
    }
    if (v != app::EmfVerdict::ok) {
      EXPECT_EQ(v, app::EmfVerdict::frame_lost) << "w " << w << " delta " << delta << " emf " << emf_scale;
      return k + 1;
    }
  }
  return -1;
}

TEST(EmfFrameTest, ConsistentFrameNeverTrips) {
  for (const double w : {80.0, 157.0, -157.0, 500.0})
    for (const double delta : {0.0, 0.3, -0.5})  // 0.5 rad is inside the 45 deg band
      EXPECT_EQ(periods_to_trip(w, delta, 0.05, 0.7, 1.0, 20000), -1) << "w " << w << " delta " << delta;
}

TEST(EmfFrameTest, AngleErrorBeyond45DegreesTripsAfterThe20msWindow) {
  for (const double delta : {1.0, -1.0, 2.5, 3.1}) {
    const int n = periods_to_trip(157.0, delta, 0.0, 0.5, 1.0, 20000);
    // the 2^-6 filter needs a few tau (64 periods) to cross, then 400 periods: 400..700
    EXPECT_GE(n, static_cast<int>(app::kSyncTripPeriods)) << "delta " << delta;
    EXPECT_LE(n, static_cast<int>(app::kSyncTripPeriods) + 300) << "delta " << delta;
  }
}

// The main loop judges every kSyncStridePeriods-th period: the same verdicts, a trip at most one
// stride later or earlier than a monitor judging every period (the count moves by the stride).
TEST(EmfFrameTest, JudgedEveryFewPeriodsItTripsWithinAStrideOfEveryPeriod) {
  const int stride = static_cast<int>(app::kSyncStridePeriods);
  for (const double w : {80.0, 157.0, -157.0})
    for (const double delta : {0.0, 0.3, -0.5})
      EXPECT_EQ(periods_to_trip(w, delta, 0.05, 0.7, 1.0, 20000, stride), -1) << "w " << w << " delta " << delta;
  for (const double delta : {1.0, -1.0, 2.5, 3.1}) {
    const int n1 = periods_to_trip(157.0, delta, 0.0, 0.5, 1.0, 20000);
    const int ns = periods_to_trip(157.0, delta, 0.0, 0.5, 1.0, 20000, stride);
    EXPECT_GT(ns, 0) << "delta " << delta;
    EXPECT_LE(std::abs(ns - n1), stride) << "delta " << delta;
  }
  EXPECT_GT(periods_to_trip(157.0, 0.0, 0.0, 0.5, 0.0, 20000, stride), 0);  // stalled rotor, turning frame
}

TEST(EmfFrameTest, StalledRotorUnderATurningFrameTrips) {
  // no back-EMF where 157 rad/s should produce phi w = 3.8 V
  EXPECT_GT(periods_to_trip(157.0, 0.0, 0.0, 0.5, 0.0, 20000), 0);
  // a quarter of the expected EMF: still inconsistent (threshold phi w / 4)
  EXPECT_GT(periods_to_trip(157.0, 0.0, 0.0, 0.5, 0.2, 20000), 0);
}

// The bus-reading check: the applied (believed) voltage is the one the motor takes divided by
// k = v_bus_true / v_bus_measured, in a frame delta off the rotor's; r_scale / l_scale: the motor's
// R and L against the firmware's. frame_known: the encoder's frame (delta must be 0 then).
int bus_periods_to_trip(double w, double i_d, double i_q, double k, double r_scale, double l_scale, double delta,
                        bool frame_known, int max_periods) {
  app::EmfMonitor m;
  const double ed = -kPhi * w * std::sin(delta), eq = kPhi * w * std::cos(delta);
  const double vd = (kR * r_scale * i_d - w * kL * l_scale * i_q + ed) / k;
  const double vq = (kR * r_scale * i_q + w * kL * l_scale * i_d + eq) / k;
  for (int n = 0; n < max_periods; ++n) {
    const app::EmfVerdict v = m.step(foc::DQ{volts(vd), volts(vq)}, foc::DQ{amps(i_d), amps(i_q)},
                                     static_cast<std::int32_t>(std::lround(w * 65536.0)), kC, frame_known);
    if (v == app::EmfVerdict::scale_implausible) return n + 1;  // (the frame test's verdicts: its own tests above)
  }
  return -1;
}
TEST(EmfScaleTest, APlausibleReadingNeverTrips) {
  // the tolerance suite's resistance range (x0.8 .. x1.4) and L x0.5 .. x1.5, motoring and braking,
  // any current the drive allows, with a true reading: the check holds or finds it plausible
  for (const bool known : {true, false})
    for (const double w : {80.0, 157.0, -157.0, 600.0})
      for (const double i_q : {-1.6, -0.4, 0.0, 0.4, 1.6})
        for (const double i_d : {0.0, 1.0})
          for (const double r : {0.8, 1.0, 1.4})
            for (const double l : {0.5, 1.5})
              for (const double delta : known ? std::vector<double>{0.0} : std::vector<double>{-0.7, 0.0, 0.7})
                EXPECT_EQ(bus_periods_to_trip(w, i_d, w > 0 ? i_q : -i_q, 1.0, r, l, delta, known, 6000), -1)
                    << "known " << known << " w " << w << " i_q " << i_q << " i_d " << i_d << " r " << r << " l " << l
                    << " delta " << delta;
}
TEST(EmfScaleTest, AReadingOffByMoreThanThreeHalvesTripsWithin50ms) {
  // light load (a judged point in either frame), the frame 0.5 rad off when estimated
  for (const bool known : {true, false})
    for (const double k : {1.72, 0.55}) {
      const int n = bus_periods_to_trip(314.0, 0.0, 0.1, k, 1.0, 1.0, known ? 0.0 : 0.5, known, 20000);
      EXPECT_GE(n, static_cast<int>(app::kSyncTripPeriods)) << "known " << known << " k " << k;
      EXPECT_LE(n, 1000) << "known " << known << " k " << k;
    }
}
TEST(EmfScaleTest, ASensorlessFrameOffBeyond45DegreesIsTheFrameTestsCase) {
  // a frame 60 deg off with the bus reading 1.72 low: the scale count holds, the frame test trips
  app::EmfMonitor m;
  const bool frame_known = false;  // sensorless
  const double w = 314.0, delta = 1.05, k = 1.72;
  const foc::DQ v{volts(-kPhi * w * std::sin(delta) / k), volts(kPhi * w * std::cos(delta) / k)};
  app::EmfVerdict last = app::EmfVerdict::ok;
  for (int n = 0; n < 4000 && last == app::EmfVerdict::ok; ++n) last = m.step(v, foc::DQ{0, 0}, static_cast<std::int32_t>(w * 65536.0), kC, frame_known);
  EXPECT_EQ(last, app::EmfVerdict::frame_lost);
}
TEST(EmfScaleTest, ALargeCurrentStepOnA359mHMotorIsNotABusError) {
  // the paper's motor at start: L di/dt dominates the equation; with it modelled the check holds
  // (too uncertain) or agrees, never trips
  constexpr double kLp = 0.359;
  constexpr app::SyncCoefs kP = app::make_sync_coefs(kR, kLp, kPhi, hinf::pu::kIBase_A, hinf::pu::kVBase_V, 60.0);
  static_assert(kP.ok, "coefficients");
  app::EmfMonitor m;
  const double w = 157.0, di_per_period = 0.5 / 2000.0;  // 0.5 A in 0.1 s
  double i_q = 0.0;
  for (int n = 0; n < 2000; ++n) {
    i_q += di_per_period;
    const double vq = kR * i_q + kLp * di_per_period * hinf::pu::kPwmPeriodsPerSecond + kPhi * w;
    ASSERT_EQ(m.step(foc::DQ{volts(-w * kLp * i_q), volts(vq)}, foc::DQ{0, amps(i_q)},
                     static_cast<std::int32_t>(w * 65536.0), kP, true),
              app::EmfVerdict::ok)
        << n;
  }
}

// A sensorless frame lost under a locked rotor is by chance consistent for a while: that does not
// clear the evidence, so the monitor still trips (on the code before, one consistent period reset
// the count and 5 x 64 inconsistent periods never reached 400).
TEST(EmfFrameTest, AnIntermittentlyConsistentLostFrameStillTrips) {
  app::EmfMonitor m;
  const bool frame_known = false;  // sensorless
  const double kW = 157.0;
  int trip = -1;
  for (int k = 0; k < 4000 && trip < 0; ++k) {
    const double eq = (k / 64) % 6 == 5 ? kPhi * kW : 0.0;  // 3.2 ms stretches: 5 stalled (no EMF), 1 consistent
    const app::EmfVerdict v = m.step(foc::DQ{0, volts(kR * 0.5 + eq)}, foc::DQ{0, amps(0.5)},
                                     static_cast<std::int32_t>(std::lround(kW * 65536.0)), kC, frame_known);
    if (v != app::EmfVerdict::ok) {
      EXPECT_EQ(v, app::EmfVerdict::frame_lost);
      trip = k + 1;
    }
  }
  EXPECT_GT(trip, 0) << "never tripped";
  EXPECT_LE(trip, 1000) << "within 50 ms";
}

TEST(EmfFrameTest, BelowTheMinimumSpeedItNeverJudges) {
  EXPECT_EQ(periods_to_trip(50.0, 2.5, 0.0, 0.5, 1.0, 20000), -1);
  EXPECT_EQ(periods_to_trip(-50.0, 0.0, 0.0, 0.5, 0.0, 20000), -1);
}

}  // namespace
