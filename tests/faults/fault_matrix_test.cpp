// Fault-injection matrix (label `faults`): every fault kind of config/scenarios/faults/ at several
// operating points (3 speeds x 2 ADC noise seeds x 2 injection instants, each design it applies
// to, with and without the hardware break where the break is the first protection), through the
// scenario runner with the REAL firmware application. Each point is one test (one ctest entry:
// they run in parallel) and asserts at that point: the fault code, the gate-off latency against
// its budget, the peak phase current <= 1.2 x i_trip and the snapshot (state and the quantity the
// fault is about). Budgets (issue 14): 1 PWM period from the condition for an overcurrent (the
// hardware break: the same period), 2 for a bus fault, 50 ms from the injection for stall, loss of
// synchronism, open phase and the plausibility checks (phase sum, bus channel stuck, bus reading); the others in their case.
//
// A run is short: the scenario's constant speed is reached by the jerk-limited ramp (RUN at
// 0.3 s), the fault comes 50 ms after the ramp (plus 13.7 ms for the second instant: another
// electrical angle), the run ends 80 ms after it. The whole table (run the binary directly):
//     build/host/tests/faults/fault_matrix_tests
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "app/app_state.h"
#include "hal/hal.h"
#include "sim/fault_names.h"
#include "sim/outcome.h"
#include "sim/runner.h"

namespace hinf::sim {
namespace {

using app::FaultCode;
const AppHooks kApp{&hinf::app::init, &hinf::app::isr_adc_eoc, &hinf::app::background};
constexpr double kTs = 50e-6;                  // 20 kHz (board file)
constexpr double kPeakMaxOverTrip = 1.2;       // issue 14
constexpr double kSlowBudgetPeriods = 0.050 / kTs;  // 50 ms

enum class Budget {
  overcurrent,  // <= 1 period from the condition
  bus,          // <= 2 periods from the condition
  slow,         // <= 50 ms from the injection
  keepalive,    // the keep-alive time (20 ms) + 2 periods from the injection
  overspeed,    // the persistence (5 ms) + 2 periods from the true speed crossing overspeed_rpm
  ride_through, // no fault
};

// What the snapshot must show besides state=run.
enum class Snap { speed_kept, speed_lost, speed_over, bus_high, bus_low, none };

struct Kind {
  const char* scenario;            // config/scenarios/faults/<scenario>.toml
  std::vector<FaultCode> codes;    // accepted codes (the first is the one expected with the break present)
  Budget budget;
  Snap snap;
  const char* design = "pi";
  const char* angle = "true";
  // without the break: the code and budget (none: the case has no break variant)
  bool no_break_variant = false;
  FaultCode code_no_break = FaultCode::none;
  Budget budget_no_break = Budget::slow;
  // time from the injection until the condition the detector must see (a drift's crossing of
  // its threshold): the slow budget counts from there, and no trip may come before it
  double condition_s = 0.0;
};

const std::vector<Kind>& kinds() {
  static const std::vector<Kind> k = {
      {"short_plus_a", {FaultCode::break_input}, Budget::overcurrent, Snap::speed_kept, "pi", "true", true, FaultCode::overcurrent, Budget::overcurrent},
      {"short_minus_b", {FaultCode::break_input}, Budget::overcurrent, Snap::speed_kept, "pi", "true", true, FaultCode::phase_sum, Budget::slow},
      {"phase_short_ab", {FaultCode::break_input}, Budget::overcurrent, Snap::speed_kept},
      {"bus_sag", {FaultCode::bus_undervoltage}, Budget::bus, Snap::bus_low},
      {"bus_surge", {FaultCode::bus_overvoltage}, Budget::bus, Snap::bus_high},
      // the speed loop drives the current into a held rotor: the stall detector, or the software
      // overcurrent first where the current loop overshoots 1.1 i_max (early instants, measured)
      {"locked_rotor", {FaultCode::stall, FaultCode::overcurrent}, Budget::slow, Snap::none},
      {"load_step", {FaultCode::stall, FaultCode::overcurrent}, Budget::slow, Snap::none},
      // at 1000 rpm an open phase can stall the rotor before the detector's 1/3 turn has passed; at
      // 2000 rpm the unbalanced motor can break the voltage equation of the bus check first
      {"open_phase_c", {FaultCode::open_phase, FaultCode::stall, FaultCode::bus_implausible}, Budget::slow, Snap::none},
      // the current loop acts on the wrong reading at once: at 3000 rpm near a zero of i_a the
      // current reaches the trip levels before the phase-sum CUSUM does
      {"adc_stuck_ia", {FaultCode::phase_sum, FaultCode::overcurrent, FaultCode::break_input}, Budget::slow, Snap::none},
      {"adc_offset_ib_run", {FaultCode::phase_sum}, Budget::slow, Snap::speed_kept},
      {"adc_drift_ic", {FaultCode::phase_sum}, Budget::slow, Snap::speed_kept},
      {"encoder_loss", {FaultCode::stall}, Budget::slow, Snap::none},
      {"encoder_glitch", {}, Budget::ride_through, Snap::none},
      {"command_timeout", {FaultCode::command_timeout}, Budget::keepalive, Snap::speed_kept},
      // the bus channel stuck at 48 V while the source surges to 60 V: the stuck check (10 ms)
      {"bus_stuck_surge", {FaultCode::bus_sensor_stuck}, Budget::slow, Snap::speed_kept},
      // the bus channel 1300 counts low (inside the window): the voltage equation disagrees
      {"bus_offset_low", {FaultCode::bus_implausible}, Budget::slow, Snap::speed_kept},
      // the bus channel drifting 4000 counts/s low: it leaves [2/3, 3/2] of the true 48 V after
      // 1032 counts (scenario file)
      {"bus_drift_low", {FaultCode::bus_implausible}, Budget::slow, Snap::speed_kept, "pi", "true", false, FaultCode::none,
       Budget::slow, 1032.0 / 4000.0},
      {"overspeed_overhauling", {FaultCode::overspeed}, Budget::overspeed, Snap::speed_over},
      // sensorless: the frame runs on without the back-EMF it expects; the first protection to see
      // it stops the drive (the monitor that must be the detector: tests/faults/faults_test.cpp)
      {"locked_rotor_sensorless", {FaultCode::loss_of_sync, FaultCode::overcurrent, FaultCode::overspeed, FaultCode::break_input},
       Budget::slow, Snap::none, "robust", "estimated"},
      {"load_step_sensorless", {FaultCode::loss_of_sync, FaultCode::overcurrent, FaultCode::overspeed, FaultCode::break_input},
       Budget::slow, Snap::none, "robust", "estimated"},
      // on a 12 V bus the currents stay below the overcurrent: loss of synchronism only
      {"locked_rotor_sensorless_12V", {FaultCode::loss_of_sync}, Budget::slow, Snap::none, "robust", "estimated"},
      // the same with the emulator's shipped sensorless design: its estimator follows the locked
      // rotor down (no lost frame), its current limit holds: the stall detector on the estimate
      {"locked_rotor_sensorless", {FaultCode::stall, FaultCode::loss_of_sync, FaultCode::overcurrent, FaultCode::break_input},
       Budget::slow, Snap::none, "robust_adapt", "estimated"},
      {"load_step_sensorless", {FaultCode::stall, FaultCode::loss_of_sync, FaultCode::overcurrent, FaultCode::break_input},
       Budget::slow, Snap::none, "robust_adapt", "estimated"},
      {"locked_rotor_sensorless_12V", {FaultCode::stall, FaultCode::loss_of_sync}, Budget::slow, Snap::none, "robust_adapt", "estimated"},
  };
  return k;
}

struct Point {
  int kind;
  double rpm;
  std::uint64_t seed;
  int instant;  // 0, 1
  bool brk;     // hardware break present
};

std::vector<Point> points() {
  std::vector<Point> p;
  for (int k = 0; k < static_cast<int>(kinds().size()); ++k) {
    const Kind& kd = kinds()[static_cast<std::size_t>(k)];
    // the sensorless design runs up to ~1500 rpm on this motor's table (config/designs)
    const std::vector<double> speeds = std::string(kd.design).rfind("robust", 0) == 0 ? std::vector<double>{750, 1000, 1500}
                                                                          : std::vector<double>{1000, 2000, 3000};
    for (double rpm : speeds) {
      for (std::uint64_t seed : {7U, 8U}) {
        for (int inst : {0, 1}) {
          p.push_back(Point{k, rpm, seed, inst, true});
          if (kd.no_break_variant) p.push_back(Point{k, rpm, seed, inst, false});
        }
      }
    }
  }
  return p;
}

std::string point_name(const Point& p) {
  char b[160];
  const Kind& kd = kinds()[static_cast<std::size_t>(p.kind)];
  const bool adapt = std::string(kd.design) == "robust_adapt";
  std::snprintf(b, sizeof b, "%s%s_%grpm_seed%llu_t%d%s", kd.scenario, adapt ? "_adapt" : "", p.rpm,
                static_cast<unsigned long long>(p.seed), p.instant, p.brk ? "" : "_nobreak");
  return b;
}

std::string fmt(double v, const char* f = "%.3g") {
  if (std::isnan(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

// Parses "key=<int>" from the fault line; fails the test if absent.
long field(const FaultResult& r, const std::string& key) {
  const std::size_t p = r.fault_line.find(" " + key + "=");
  EXPECT_NE(p, std::string::npos) << key << " in '" << r.fault_line << "'";
  return p == std::string::npos ? 0 : std::atol(r.fault_line.c_str() + p + key.size() + 2);
}

std::vector<std::string>& table() {
  static std::vector<std::string> t;
  return t;
}
class Table : public ::testing::Environment {
 public:
  void TearDown() override {
    if (table().empty()) return;
    std::printf("\n| point | design | code | gate-off, periods from injection | from condition | peak / i_trip (A) |\n|---|---|---|---|---|---|\n");
    for (const std::string& r : table()) std::printf("%s\n", r.c_str());
  }
};
const auto* const kTable = ::testing::AddGlobalTestEnvironment(new Table);

class FaultMatrix : public ::testing::TestWithParam<Point> {};

TEST_P(FaultMatrix, BudgetsAtThisOperatingPoint) {
  const Point& p = GetParam();
  const Kind& kd = kinds()[static_cast<std::size_t>(p.kind)];
  Scenario sc = load_scenario(std::string(HINF_SOURCE_DIR) + "/config/scenarios/faults/" + kd.scenario + ".toml");
  ASSERT_EQ(sc.ref_profile, RefProfile::constant);
  ASSERT_FALSE(sc.faults.empty());
  // the operating point: speed, seed, injection instant (every [[fault]] shifted alike), break
  const double w = p.rpm * 6.283185307179586 / 60.0;
  const double t_ramp_end = 0.3 + w / 1000.0 + 0.01;  // a_max 1000 rad/s^2, j_max 1e5 rad/s^3 (app_state.h defaults)
  const double t_inj = t_ramp_end + 0.05 + 0.0137 * p.instant;
  const double shift = t_inj - sc.faults[0].t_s;
  double t_last = 0;
  for (FaultSpec& f : sc.faults) {
    f.t_s += shift;
    t_last = std::max(t_last, f.t_s);
  }
  sc.ref_value = p.rpm;
  sc.seed = p.seed;
  sc.break_comparator = p.brk;
  sc.duration_s = t_last + kd.condition_s + 0.08;
  sc.settle_time_s = std::min(sc.settle_time_s, t_ramp_end);
  RunOptions o;
  o.design = kd.design;
  o.angle = kd.angle;
  o.plot = false;
  const Metrics m = run_scenario(sc, o, kApp);
  ASSERT_EQ(m.injected.size(), sc.faults.size());
  const FaultResult& r = m.injected.back();  // the last injected fault carries the measurement
  const std::vector<FaultCode> codes = p.brk ? kd.codes : std::vector<FaultCode>{kd.code_no_break};
  const Budget budget = p.brk ? kd.budget : kd.budget_no_break;
  table().push_back("| " + point_name(p) + " | " + kd.design + " | " +
                    (r.fault_code >= 0 ? std::to_string(r.fault_code) + " " + fault_name(r.fault_code) : std::string("none")) + " | " +
                    fmt(r.latency_periods, "%.4g") + " | " + fmt(r.latency_from_condition_periods, "%.3g") + " | " +
                    fmt(r.peak_over_trip, "%.3f") + " (" + fmt(r.peak_phase_current_A, "%.3f") + ") |");
  std::printf("[ matrix ] %s\n[ matrix ]   line: %s\n", table().back().c_str(), r.fault_line.c_str());

  EXPECT_LE(r.peak_over_trip, kPeakMaxOverTrip);
  EXPECT_FALSE(r.gates_were_off) << "the drive ran when the fault came";
  if (budget == Budget::ride_through) {
    EXPECT_EQ(r.fault_code, -1) << r.fault_line;
    EXPECT_TRUE(m.faults.empty()) << m.faults.front().kind;
    return;
  }
  ASSERT_FALSE(r.fault_line.empty()) << "no fault reported";
  EXPECT_TRUE(std::find_if(codes.begin(), codes.end(), [&](FaultCode c) { return static_cast<int>(c) == r.fault_code; }) != codes.end())
      << r.fault_line;
  switch (budget) {
    case Budget::overcurrent: EXPECT_LE(r.latency_from_condition_periods, 1.0); break;
    case Budget::bus: EXPECT_LE(r.latency_from_condition_periods, 2.0); break;
    case Budget::slow:
      EXPECT_LE(r.latency_periods, kd.condition_s / kTs + kSlowBudgetPeriods);
      EXPECT_GE(r.latency_periods, kd.condition_s / kTs) << "before the condition";
      break;
    case Budget::keepalive: EXPECT_LE(r.latency_periods, 0.020 / kTs + 2.0); break;
    case Budget::overspeed: EXPECT_LE(r.latency_from_condition_periods, 0.005 / kTs + 2.0); break;
    case Budget::ride_through: break;
  }
  // the snapshot: the state before the fault, the speed the drive ran on, the bus
  EXPECT_NE(r.snapshot.find("state=run"), std::string::npos) << r.fault_line;
  const double w_snap = field(r, "omega_mrad_s") * 1e-3;
  const double v_snap = field(r, "v_bus_mV") * 1e-3;
  switch (kd.snap) {
    case Snap::speed_kept: EXPECT_NEAR(w_snap, w, 0.25 * w) << "the speed the drive ran on"; break;
    case Snap::speed_lost: EXPECT_LT(w_snap, 0.25 * w) << "stalled"; break;
    case Snap::speed_over: EXPECT_GT(w_snap, sc.board.overspeed_rpm * 6.283185307179586 / 60.0); break;
    case Snap::bus_high: EXPECT_GT(v_snap, sc.board.v_bus_max_V); break;
    case Snap::bus_low: EXPECT_LT(v_snap, sc.board.v_bus_min_V); break;
    case Snap::none: break;
  }
}

INSTANTIATE_TEST_SUITE_P(Points, FaultMatrix, ::testing::ValuesIn(points()),
                         [](const ::testing::TestParamInfo<Point>& i) { return point_name(i.param); });

}  // namespace
}  // namespace hinf::sim
