// Loss-of-synchronism monitor (firmware/app/sync.h) on synthetic back-EMF: the voltage the motor
// equation gives for a frame angle error delta, and the cases that must (not) trip.
#include <gtest/gtest.h>

#include <cmath>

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
// e = phi w (-sin delta, cos delta). Returns the number of periods until a trip (or -1).
int periods_to_trip(double w, double delta, double i_d, double i_q, double emf_scale, int max_periods) {
  app::SyncMonitor m;
  const double ed = -kPhi * w * emf_scale * std::sin(delta), eq = kPhi * w * emf_scale * std::cos(delta);
  const double vd = kR * i_d - w * kL * i_q + ed, vq = kR * i_q + w * kL * i_d + eq;
  const auto w_q16 = static_cast<std::int32_t>(std::lround(w * 65536.0));
  for (int k = 0; k < max_periods; ++k) {
    if (m.step(foc::DQ{volts(vd), volts(vq)}, foc::DQ{amps(i_d), amps(i_q)}, w_q16, kC)) return k + 1;
  }
  return -1;
}

TEST(SyncMonitor, ConsistentFrameNeverTrips) {
  for (const double w : {80.0, 157.0, -157.0, 500.0})
    for (const double delta : {0.0, 0.3, -0.5})  // 0.5 rad is inside the 45 deg band
      EXPECT_EQ(periods_to_trip(w, delta, 0.05, 0.7, 1.0, 20000), -1) << "w " << w << " delta " << delta;
}

TEST(SyncMonitor, AngleErrorBeyond45DegreesTripsAfterThe20msWindow) {
  for (const double delta : {1.0, -1.0, 2.5, 3.1}) {
    const int n = periods_to_trip(157.0, delta, 0.0, 0.5, 1.0, 20000);
    // the 2^-6 filter needs a few tau (64 periods) to cross, then 400 periods: 400..700
    EXPECT_GE(n, static_cast<int>(app::kSyncTripPeriods)) << "delta " << delta;
    EXPECT_LE(n, static_cast<int>(app::kSyncTripPeriods) + 300) << "delta " << delta;
  }
}

TEST(SyncMonitor, StalledRotorUnderATurningFrameTrips) {
  // no back-EMF where 157 rad/s should produce phi w = 3.8 V
  EXPECT_GT(periods_to_trip(157.0, 0.0, 0.0, 0.5, 0.0, 20000), 0);
  // a quarter of the expected EMF: still inconsistent (threshold phi w / 4)
  EXPECT_GT(periods_to_trip(157.0, 0.0, 0.0, 0.5, 0.2, 20000), 0);
}

// The bus-reading check with the encoder's frame: the applied (believed) q voltage is the needed
// one divided by k = v_bus_true / v_bus_measured; r_scale: the motor's R against the firmware's.
int bus_periods_to_trip(double w, double i_q, double k, double r_scale, int max_periods) {
  app::BusScaleMonitor m;
  const double vq = (kR * r_scale * i_q + kPhi * w) / k;
  for (int n = 0; n < max_periods; ++n) {
    if (m.step(foc::DQ{0, volts(vq)}, foc::DQ{0, amps(i_q)}, static_cast<std::int32_t>(std::lround(w * 65536.0)), kC)) return n + 1;
  }
  return -1;
}
TEST(BusScaleMonitor, APlausibleReadingNeverTrips) {
  // at 1.5 A and the lowest speed judged: the tolerance suite's resistance range (x0.8 .. x1.4) with
  // a true reading, or a reading 20 % off with the nominal resistance (both at once can trip)
  const double cases[][2] = {{1.0, 0.8}, {1.0, 1.4}, {1.2, 1.0}, {0.8, 1.0}};
  for (const double w : {80.0, 157.0, -157.0, 600.0})
    for (const auto& kr : cases)
      EXPECT_EQ(bus_periods_to_trip(w, w > 0 ? 1.5 : -1.5, kr[0], kr[1], 20000), -1) << "w " << w << " k " << kr[0] << " r " << kr[1];
}
TEST(BusScaleMonitor, AReadingOffByMoreThanThreeHalvesTripsWithin50ms) {
  for (const double k : {1.7, 0.55}) {
    const int n = bus_periods_to_trip(157.0, 0.5, k, 1.0, 20000);
    EXPECT_GE(n, static_cast<int>(app::kSyncTripPeriods)) << "k " << k;
    EXPECT_LE(n, 1000) << "k " << k;
  }
}

// A sensorless frame lost under a locked rotor is by chance consistent for a while: that does not
// clear the evidence, so the monitor still trips (on the code before, one consistent period reset
// the count and 5 x 64 inconsistent periods never reached 400).
TEST(SyncMonitor, AnIntermittentlyConsistentLostFrameStillTrips) {
  app::SyncMonitor m;
  const double kW = 157.0;
  int trip = -1;
  for (int k = 0; k < 4000 && trip < 0; ++k) {
    const double eq = (k / 64) % 6 == 5 ? kPhi * kW : 0.0;  // 3.2 ms stretches: 5 stalled (no EMF), 1 consistent
    if (m.step(foc::DQ{0, volts(kR * 0.5 + eq)}, foc::DQ{0, amps(0.5)}, static_cast<std::int32_t>(std::lround(kW * 65536.0)), kC)) {
      trip = k + 1;
    }
  }
  EXPECT_GT(trip, 0) << "never tripped";
  EXPECT_LE(trip, 1000) << "within 50 ms";
}

TEST(SyncMonitor, BelowTheMinimumSpeedItNeverJudges) {
  EXPECT_EQ(periods_to_trip(50.0, 2.5, 0.0, 0.5, 1.0, 20000), -1);
  EXPECT_EQ(periods_to_trip(-50.0, 0.0, 0.0, 0.5, 0.0, 20000), -1);
}

}  // namespace
