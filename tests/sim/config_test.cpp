// Bad input in board, motor and scenario files: clear errors naming file, line and key.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "sim/config.h"
#include "sim_test_util.h"

namespace hinf::sim {
namespace {

namespace fs = std::filesystem;

std::string write_tmp(const std::string& name, const std::string& text) {
  const fs::path dir = fs::temp_directory_path() / "hinf_sim_config_test";
  fs::create_directories(dir);
  const fs::path p = dir / name;
  std::ofstream(p) << text;
  return p.string();
}

std::string scenario_text(const std::string& extra_scenario, const std::string& extra = "") {
  return "[scenario]\nname = \"t\"\nduration_s = 1.0\nmotor = \"" + test::source_path("config/motors/table1_L3m59.toml") +
         "\"\nboard = \"" + test::source_path("config/boards/nucleo_g431rb_ihm07m1.toml") + "\"\n" + extra_scenario +
         "\n[reference]\nprofile = \"paper31\"\nunit = \"rpm\"\n" + extra;
}

std::string error_of(const std::string& path) {
  try {
    load_scenario(path);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(SimConfig, ValidScenarioLoads) {
  const Scenario s = load_scenario(write_tmp("ok.toml", scenario_text("")));
  EXPECT_EQ(s.motor.L_H, 3.59e-3);
  EXPECT_TRUE(s.motor.KT_defaulted);
  EXPECT_DOUBLE_EQ(s.motor.KT_NmPerA, 1.5 * 24.5e-3);
}

TEST(SimConfig, UnknownKeyNamesFileLineAndKey) {
  const std::string p = write_tmp("unknown.toml", scenario_text("bogus_key = 3"));
  const std::string e = error_of(p);
  EXPECT_NE(e.find(p + ":6:"), std::string::npos) << e;
  EXPECT_NE(e.find("scenario.bogus_key"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key"), std::string::npos) << e;
}

TEST(SimConfig, UnknownSectionIsAnError) {
  const std::string e = error_of(write_tmp("sec.toml", scenario_text("", "[lod]\nkind = \"sine\"\n")));
  EXPECT_NE(e.find("unknown section [lod]"), std::string::npos) << e;
}

TEST(SimConfig, MissingMotorFileNamesTheKey) {
  std::string t = scenario_text("");
  t.replace(t.find("table1_L3m59.toml"), 17, "no_such_motor.toml");
  const std::string e = error_of(write_tmp("missing.toml", t));
  EXPECT_NE(e.find("scenario.motor"), std::string::npos) << e;
  EXPECT_NE(e.find("file not found"), std::string::npos) << e;
}

TEST(SimConfig, NonPhysicalValuesAreRejected) {
  EXPECT_NE(error_of(write_tmp("neg.toml", scenario_text("", "[[load]]\nkind = \"sine\"\namplitude_Nm = 1e3\nfreq_Hz = 5\n")))
                .find("load.amplitude_Nm"),
            std::string::npos);
  std::string t = scenario_text("");
  t.replace(t.find("duration_s = 1.0"), 16, "duration_s = -1.0");
  const std::string e = error_of(write_tmp("dur.toml", t));
  EXPECT_NE(e.find("scenario.duration_s"), std::string::npos) << e;
  EXPECT_NE(e.find("must be > 0"), std::string::npos) << e;
  const std::string m = write_tmp("motor_bad.toml",
                                  "[motor]\nname = \"x\"\nR_ohm = -4.3\nL_H = 1e-3\nphi_Wb = 0.02\npole_pairs = 1\n"
                                  "F_Nms = 0\nJ_kgm2 = 1e-6\n");
  try {
    load_motor(m);
    FAIL();
  } catch (const ConfigError& err) {
    EXPECT_NE(std::string(err.what()).find(m + ":3: key 'motor.R_ohm'"), std::string::npos) << err.what();
  }
}

TEST(SimConfig, ReferenceUnitIsRequired) {
  std::string t = scenario_text("");
  t.replace(t.find("unit = \"rpm\"\n"), 13, "");
  EXPECT_NE(error_of(write_tmp("unit.toml", t)).find("reference.unit"), std::string::npos);
}

TEST(SimConfig, SyntaxErrorNamesTheLine) {
  const std::string e = error_of(write_tmp("syntax.toml", scenario_text("seed = = 3")));
  EXPECT_NE(e.find("syntax.toml:6:"), std::string::npos) << e;
}

TEST(SimConfig, ShippedScenariosLoad) {
  int n = 0;
  for (const auto& f : fs::recursive_directory_iterator(test::source_path("config/scenarios"))) {  // faults/, examples/ too
    if (f.path().extension() != ".toml") continue;
    EXPECT_NO_THROW(load_scenario(f.path().string())) << f.path();
    ++n;
  }
  EXPECT_GE(n, 7 + 15 + 2);
}

TEST(SimConfig, ShippedBoardsLoad) {
  int n = 0;
  for (const auto& f : fs::directory_iterator(test::source_path("config/boards"))) {
    if (f.path().extension() != ".toml") continue;
    EXPECT_NO_THROW(load_board(f.path().string())) << f.path();
    ++n;
  }
  EXPECT_GE(n, 1);
}

TEST(SimConfig, BoardMustMatchTheFirmwareConstants) {
  Board b = test::default_board();
  EXPECT_NO_THROW(check_board_matches_firmware(b));
  b.amp_gain = 1.53;
  try {
    check_board_matches_firmware(b);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("current_sense.amp_gain"), std::string::npos) << e.what();
  }
}

// A segments reference as text (profile, limits and the [[segment]] entries in rpm) and its loads.
std::string segments_text(const std::string& reference_keys, const std::string& rest) {
  std::string t = scenario_text("");
  t.replace(t.find("profile = \"paper31\""), 19, "profile = \"segments\"");
  return t + reference_keys + rest;
}

TEST(SimConfig, SegmentsFollowTheLimitsAndLoadTermsAddUp) {
  const Scenario s = load_scenario(write_tmp(
      "seg.toml", segments_text("accel_max = 3000\njerk_max = 60000\n",
                                "[[segment]]\nkind = \"hold\"\nduration_s = 0.5\n[[segment]]\nkind = \"ramp\"\nto = 600\n"
                                "[[segment]]\nkind = \"ramp\"\nto = 500\n"
                                "[[load]]\nkind = \"constant\"\nvalue_Nm = 1e-3\n[[load]]\nkind = \"step\"\nvalue_Nm = 2e-3\nt_s = 0.2\n"
                                "[[load]]\nkind = \"ramp\"\nvalue_Nm = 4e-3\nt_s = 0.5\nduration_s = 0.5\n"
                                "[[load]]\nkind = \"sine\"\namplitude_Nm = 1e-3\nfreq_Hz = 2\n"
                                "[[load]]\nkind = \"speed_proportional\"\nk_Nms = 1e-5\n")));
  const double rpm = 2 * M_PI / 60, a_max = 3000 * rpm, j_max = 60000 * rpm;
  ASSERT_EQ(s.moves.size(), 2U);
  EXPECT_DOUBLE_EQ(s.moves[0].t0_s, 0.5);
  EXPECT_DOUBLE_EQ(s.moves[1].t0_s, s.moves[0].t_end_s());  // back to back
  EXPECT_EQ(reference(s, 0.499).omega_rad_s, 0.0);
  // the long move reaches a_max (600 rpm at 3000 rpm/s: 0.2 s, longer than the 1.5 a/j = 75 ms blends)
  EXPECT_NEAR(s.moves[0].a_peak_rad_s2, a_max, 0.02 * a_max);
  EXPECT_NEAR(reference(s, s.moves[0].t_end_s()).omega_rad_s, 600 * rpm, 1e-9);
  EXPECT_NEAR(reference(s, 5.0).omega_rad_s, 500 * rpm, 1e-9);
  // continuous, |a| <= a_max, |jerk| <= j_max over both moves (1 us steps; the bounds hold
  // exactly up to the difference quotient's error, relative 1e-6)
  const double dt = 1e-6;
  RefSample prev = reference(s, 0.5);
  double max_a = 0, max_j = 0, max_dw = 0;
  for (double t = 0.5 + dt; t < s.moves[1].t_end_s() + 0.01; t += dt) {
    const RefSample r = reference(s, t);
    max_dw = std::max(max_dw, std::fabs(r.omega_rad_s - prev.omega_rad_s) / dt);
    max_a = std::max(max_a, std::fabs(r.domega_rad_s2));
    max_j = std::max(max_j, std::fabs(r.domega_rad_s2 - prev.domega_rad_s2) / dt);
    prev = r;
  }
  EXPECT_LE(max_a, a_max * (1 + 1e-9));
  EXPECT_LE(max_dw, a_max * (1 + 1e-6));  // the speed has no jump
  EXPECT_LE(max_j, j_max * (1 + 1e-6));
  EXPECT_GT(max_j, 0.9 * j_max);  // the blends use the jerk they may (rounded up to whole periods)
  // loads: constant + step (from 0.2 s) + ramp (0.5 .. 1.0 s) + sine; the speed term separately
  EXPECT_NEAR(load_torque_Nm(s, 0.1), 1e-3 + 1e-3 * std::sin(2 * M_PI * 2 * 0.1), 1e-15);
  EXPECT_NEAR(load_torque_Nm(s, 0.75), 1e-3 + 2e-3 + 2e-3 + 1e-3 * std::sin(2 * M_PI * 2 * 0.75), 1e-15);
  EXPECT_NEAR(load_torque_Nm(s, 2.0), 1e-3 + 2e-3 + 4e-3 + 1e-3 * std::sin(2 * M_PI * 2 * 2.0), 1e-15);
  EXPECT_EQ(load_speed_coefficient_Nms(s), 1e-5);
}

TEST(SimConfig, SegmentAndLoadMistakesNameTheKey) {
  const std::string hold = "[[segment]]\nkind = \"hold\"\nduration_s = 0.5\n";
  std::string e = error_of(write_tmp("seg1.toml", segments_text("jerk_max = 6e4\n", hold)));
  EXPECT_NE(e.find("key 'reference.accel_max': missing (required for profile = 'segments')"), std::string::npos) << e;
  e = error_of(write_tmp("seg2.toml", segments_text("accel_max = 3000\njerk_max = 6e4\n", "[[segment]]\nkind = \"ramp\"\n")));
  EXPECT_NE(e.find("key 'segment.to': missing"), std::string::npos) << e;
  e = error_of(write_tmp("seg3.toml", scenario_text("", hold)));
  EXPECT_NE(e.find("[[segment]]: only with [reference] profile = 'segments'"), std::string::npos) << e;
  // 2e5 rpm/s = 20944 rad/s^2: more than the planner's a Ts < 0.5 rad/s at 20 kHz
  e = error_of(write_tmp("seg4.toml", segments_text("accel_max = 2e5\njerk_max = 6e6\n", hold)));
  EXPECT_NE(e.find("key 'reference.accel_max'"), std::string::npos) << e;
  EXPECT_NE(e.find("planner"), std::string::npos) << e;
  // 1e8 rpm/s^3 = 1.05e7 rad/s^3: more than the firmware's j_max Q format holds
  e = error_of(write_tmp("seg4j.toml", segments_text("accel_max = 3000\njerk_max = 1e8\n", hold)));
  EXPECT_NE(e.find("key 'reference.jerk_max'"), std::string::npos) << e;
  EXPECT_NE(e.find("8388607 rad/s^3"), std::string::npos) << e;
  e = error_of(write_tmp("seg5.toml", segments_text("accel_max = 3000\njerk_max = 6e4\n", "")));
  EXPECT_NE(e.find("at least one [[segment]]"), std::string::npos) << e;
  e = error_of(write_tmp("load1.toml", scenario_text("", "[load]\nkind = \"sine\"\n")));
  EXPECT_NE(e.find("'load' must be an array of tables ([[load]])"), std::string::npos) << e;
  e = error_of(write_tmp("load2.toml", scenario_text("", "[[load]]\nkind = \"sine\"\namplitude_Nm = 1e-3\nfreq_Hz = 5\nvalue_Nm = 1\n")));
  EXPECT_NE(e.find("key 'load.value_Nm': unknown key for kind = 'sine'"), std::string::npos) << e;
}

TEST(SimConfig, Paper31JoinsItsPieces) {
  for (double t : {0.5, 1.5, 3.5, 4.5, 6.5, 7.5, 9.0, 9.5}) {
    EXPECT_NEAR(paper31(t - 1e-9).omega_rad_s, paper31(t + 1e-9).omega_rad_s, 1e-4) << t;
  }
  EXPECT_DOUBLE_EQ(paper31(2.0).omega_rad_s, 750);
  EXPECT_DOUBLE_EQ(paper31(8.0).omega_rad_s, -750);
}

}  // namespace
}  // namespace hinf::sim
