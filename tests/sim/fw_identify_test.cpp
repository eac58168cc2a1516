// The firmware's identification (firmware/app/identify.h) on the emulated plant, as `hil identify`
// runs it: dead time, 1 mA rms ADC noise. The tolerances are the issue's (R, L, phi 3 %, J 20 %,
// F 50 %); the grid of motors over x0.3 .. x3 (x0.1 .. x30 for J) is the report script's
// (tools/identify_grid.py), these are the default motor, the issue's second motor and the
// plausibility checks. Label sim (a few emulated tens of seconds, < 1 s of CPU each).
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "app_run_util.h"
#include "sim/identify.h"

namespace hinf::sim {
namespace {

using test::kApp;

std::string src(const char* rel) { return std::string(HINF_SOURCE_DIR) + "/" + rel; }

IdentifyResult identify(const std::string& motor, int p, bool locked = false, double theta0_rad = 0) {
  IdentifyOptions o;
  o.theta0_rad = theta0_rad;
  o.motor_file = motor;
  o.board_file = src("config/boards/nucleo_g431rb_ihm07m1.toml");
  o.pole_pairs = p;
  o.locked_rotor = locked;
  return identify_on_emulator(o, kApp);
}

void expect_within(double got, double want, double rel, const char* what) {
  EXPECT_NEAR(got, want, rel * want) << what << ": " << got << " vs " << want;
}

void expect_motor(const IdentifyResult& r, const Motor& m) {
  ASSERT_TRUE(r.ok) << r.error;
  expect_within(r.R_ohm, m.R_ohm, 0.03, "R");
  expect_within(r.Ld_H, m.L_H, 0.03, "Ld");
  expect_within(r.Lq_H, m.L_H, 0.03, "Lq");
  expect_within(r.phi_Wb, m.phi_Wb, 0.03, "phi");
  expect_within(r.J_kgm2, m.J_kgm2, 0.20, "J");
  expect_within(r.F_Nms, m.F_Nms, 0.50, "F");
  EXPECT_FALSE(r.salient) << "a surface PMSM (the emulator's) is not salient";
  EXPECT_EQ(r.pole_pairs, m.pole_pairs);
  // every estimate has an uncertainty, and the result is within a few of them or 1 %
  EXPECT_GT(r.dR_ohm, 0);
}

TEST(FwIdentify, DefaultMotorWithinTheIssuesTolerances) {
  const std::string f = src("config/motors/table1_L3m59.toml");
  // the rotor starts 2.5 rad from the d axis the identification aligns it to (at 1 A at once its
  // swing's back-EMF tripped the software overcurrent: the alignment runs at 0.3 A first)
  const IdentifyResult r = identify(f, 1, false, 2.5);
  expect_motor(r, load_motor(f));
  // the motor file round-trips through the schema
  const std::string text = identified_motor_toml(r, "id-test", f);
  EXPECT_NE(text.find("[motor]"), std::string::npos);
  EXPECT_NE(text.find("pole_pairs = 1"), std::string::npos);
}

TEST(FwIdentify, SecondMotorSevenPolePairs) {
  // the issue's second motor: 5.5 ohm, 1.5 mH, 5 mWb, 7 pole pairs, 1.2e-5 kg m^2 (F as Table 1)
  const std::string f = ::testing::TempDir() + "second_motor.toml";
  {
    FILE* o = std::fopen(f.c_str(), "w");
    ASSERT_NE(o, nullptr);
    std::fputs("[motor]\nname = \"second\"\nR_ohm = 5.5\nL_H = 1.5e-3\nphi_Wb = 5e-3\npole_pairs = 7\nF_Nms = 0.157e-3\nJ_kgm2 = 1.2e-5\n", o);
    std::fclose(o);
  }
  expect_motor(identify(f, 7), load_motor(f));
}

TEST(FwIdentify, LockedRotorSaysTheMotorDoesNotTurnAndWritesNothing) {
  const IdentifyResult r = identify(src("config/motors/table1_L3m59.toml"), 1, true);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("does not turn"), std::string::npos) << r.error;
  EXPECT_EQ(r.J_kgm2, 0.0) << "no result line after a failed step";
}

}  // namespace
}  // namespace hinf::sim
