// Bad input: each class gives an error naming the key or condition (file and line for syntax
// errors), a non-zero exit status, and nothing written.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "design.h"
#include "run.h"

using namespace hinf::gains;
namespace fs = std::filesystem;

namespace {

const char* kMotor = R"(# test motor
[motor]
name = "t"
R_ohm = 4.3
L_H = 3.59e-3
phi_Wb = 24.5e-3
pole_pairs = 1
F_Nms = 0.157e-3
J_kgm2 = 1.1e-6
)";

const char* kDesign = R"([design]
name = "t"
family = "paper"
motor = "motor.toml"

[controller]
gamma = 1e7
rho = 1.0
epsilon = 1e4
kd_radps = 8e3
kq_radps = 8e3

[reference]
unit = "rpm"
t_s   = [0.0, 0.5, 1.5, 3.5]
omega = [0.0, 0.0, 750.0, 750.0]

[grid]
variable = "i_star_A"
min = -0.1
max = 0.5
points = 9

[firmware]
f_sample_Hz = 20000
)";

class BadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("hinf_gains_bad_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "out");
    write("motor.toml", kMotor);
  }
  void TearDown() override { fs::remove_all(dir_); }
  void write(const std::string& name, const std::string& text) { std::ofstream(dir_ / name) << text; }
  static std::string replace(std::string s, const std::string& from, const std::string& to) {
    const size_t p = s.find(from);
    EXPECT_NE(p, std::string::npos) << from;
    return s.replace(p, from.size(), to);
  }
  // Loads the design; returns the InputError message ("" if none).
  std::string input_error(const std::string& design) {
    write("design.toml", design);
    try {
      load_design((dir_ / "design.toml").string());
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  // Runs the executable; returns its exit status and checks nothing was written.
  int run_tool(const std::string& design, const std::string& extra = "") {
    write("design.toml", design);
    const std::string cmd = std::string(HINF_GAINS_TOOL) + " " + (dir_ / "design.toml").string() +
                            " --out-dir " + (dir_ / "out").string() + " --no-dre " + extra + " 2>" +
                            (dir_ / "stderr.txt").string() + " >/dev/null";
    const int st = std::system(cmd.c_str());
    std::ifstream f(dir_ / "stderr.txt");
    stderr_.assign(std::istreambuf_iterator<char>(f), {});
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  }
  bool out_empty() const { return fs::is_empty(dir_ / "out"); }
  fs::path dir_;
  std::string stderr_;
};

}  // namespace

TEST_F(BadInput, BaselineIsGood) {
  EXPECT_EQ(input_error(kDesign), "");
  EXPECT_EQ(run_tool(kDesign), 0) << stderr_;
  EXPECT_TRUE(fs::exists(dir_ / "out" / "t_gains.h"));
  EXPECT_TRUE(fs::exists(dir_ / "out" / "t_gains.csv"));
  EXPECT_TRUE(fs::exists(dir_ / "out" / "t_report.md"));
}

TEST_F(BadInput, MissingKeyNamesIt) {
  const std::string d = replace(kDesign, "epsilon = 1e4\n", "");
  const std::string m = input_error(d);
  EXPECT_NE(m.find("key 'controller.epsilon': missing (required: "), std::string::npos) << m;
  EXPECT_EQ(run_tool(d), 2);
  EXPECT_TRUE(out_empty());
}

TEST_F(BadInput, UnknownKeyNamesItWithLine) {
  const std::string d = replace(kDesign, "gamma = 1e7", "gamma = 1e7\ngama = 1e7");
  const std::string m = input_error(d);
  EXPECT_NE(m.find("design.toml:8: key 'controller.gama': unknown key (did you mean 'gamma'?)"), std::string::npos) << m;
  EXPECT_EQ(run_tool(d), 2);
  EXPECT_TRUE(out_empty());
  // misspelt instead of given: the unknown key is reported next to the missing one
  const std::string m2 = input_error(replace(kDesign, "gamma = 1e7", "gama = 1e7"));
  EXPECT_NE(m2.find("design.toml:6: key 'controller.gamma': missing (required: "), std::string::npos) << m2;
  EXPECT_NE(m2.find("\n"), std::string::npos) << m2;
  EXPECT_NE(m2.find("design.toml:7: key 'controller.gama': unknown key (did you mean 'gamma'?)"), std::string::npos) << m2;
}

TEST_F(BadInput, UnknownTableIsAnError) {
  const std::string m = input_error(std::string(kDesign) + "\n[extra]\nx = 1\n");
  EXPECT_NE(m.find("unknown section [extra]"), std::string::npos) << m;
}

TEST_F(BadInput, SyntaxErrorGivesFileAndLine) {
  const std::string d = replace(kDesign, "rho = 1.0", "rho = = 1.0");
  const std::string m = input_error(d);
  EXPECT_NE(m.find("TOML syntax error"), std::string::npos) << m;
  EXPECT_NE(m.find("design.toml:8:"), std::string::npos) << m;
  EXPECT_EQ(run_tool(d), 2);
  EXPECT_NE(stderr_.find("design.toml:8:"), std::string::npos) << stderr_;
  EXPECT_TRUE(out_empty());
}

TEST_F(BadInput, WrongTypeNamesKey) {
  const std::string m = input_error(replace(kDesign, "kd_radps = 8e3", "kd_radps = \"fast\""));
  EXPECT_NE(m.find("'controller.kd_radps': expected a number"), std::string::npos) << m;
}

TEST_F(BadInput, NonPhysicalMotorValues) {
  for (const auto& [from, to, key] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"R_ohm = 4.3", "R_ohm = 0", "motor.R_ohm"},
           {"R_ohm = 4.3", "R_ohm = -1", "motor.R_ohm"},
           {"J_kgm2 = 1.1e-6", "J_kgm2 = 0.0", "motor.J_kgm2"},
           {"L_H = 3.59e-3", "L_H = -3.59e-3", "motor.L_H"},
           {"L_H = 3.59e-3", "L_H = 1e30", "motor.L_H"},
           {"F_Nms = 0.157e-3", "F_Nms = 0.0", "motor.F_Nms"},
           {"F_Nms = 0.157e-3", "F_Nms = -1.0", "motor.F_Nms"},
           {"pole_pairs = 1", "pole_pairs = 0", "motor.pole_pairs"}}) {
    write("motor.toml", replace(kMotor, from, to));
    const std::string m = input_error(kDesign);
    EXPECT_NE(m.find("motor.toml:"), std::string::npos) << m;
    EXPECT_NE(m.find("'" + key + "'"), std::string::npos) << m;
    EXPECT_EQ(run_tool(kDesign), 2);
    EXPECT_TRUE(out_empty());
  }
}

TEST_F(BadInput, NonPhysicalControllerValues) {
  EXPECT_NE(input_error(replace(kDesign, "gamma = 1e7", "gamma = -1")).find("'controller.gamma': must be > 0"), std::string::npos);
  EXPECT_NE(input_error(replace(kDesign, "f_sample_Hz = 20000", "f_sample_Hz = 0")).find("'firmware.f_sample_Hz'"), std::string::npos);
  // an upper bound too: 2 THz would be a sample period of 0 ns in the table header
  EXPECT_NE(input_error(replace(kDesign, "f_sample_Hz = 20000", "f_sample_Hz = 2e12")).find("'firmware.f_sample_Hz': must be >= 1000 and <= 1e+06 Hz"),
            std::string::npos);
}

TEST_F(BadInput, MissingMotorTable) {
  write("motor.toml", "# no table\nR_ohm = 4.3\n");
  const std::string m = input_error(kDesign);
  EXPECT_NE(m.find("motor.toml: missing section [motor]"), std::string::npos) << m;
}

TEST_F(BadInput, MissingMotorFile) {
  const std::string m = input_error(replace(kDesign, "motor.toml", "nope.toml"));
  EXPECT_NE(m.find("design.toml:4: key 'design.motor': file not found: " + (dir_ / "nope.toml").string()), std::string::npos) << m;
}

TEST_F(BadInput, GridNotCoveringReference) {
  const std::string d = replace(kDesign, "max = 0.5", "max = 0.2");
  const std::string m = input_error(d);
  EXPECT_NE(m.find("does not cover the reference"), std::string::npos) << m;
  EXPECT_EQ(run_tool(d), 2);
  EXPECT_TRUE(out_empty());
}

TEST_F(BadInput, GammaTooSmallNoStabilisingSolution) {
  const std::string d = replace(kDesign, "gamma = 1e7", "gamma = 1e4");
  write("design.toml", d);
  const Design des = load_design((dir_ / "design.toml").string());
  try {
    run_design(des, RunOptions{});
    FAIL() << "gamma = 1e4 must have no stabilising solution";
  } catch (const CheckError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("grid point i*"), std::string::npos) << m;
    EXPECT_NE(m.find("gamma = 10000"), std::string::npos) << m;
  }
  EXPECT_EQ(run_tool(d), 4);  // check failed
  EXPECT_TRUE(out_empty());
}

TEST_F(BadInput, UnstableDiscreteLoopIsAnErrorByDefault) {
  const std::string d = replace(replace(kDesign, "kd_radps = 8e3", "kd_radps = 25e3"), "kq_radps = 8e3", "kq_radps = 36e3");
  EXPECT_EQ(run_tool(d), 4);  // check failed
  EXPECT_NE(stderr_.find("UNSTABLE at f_sample = 20000 Hz"), std::string::npos) << stderr_;
  EXPECT_TRUE(out_empty());
  EXPECT_EQ(run_tool(d, "--discrete-check report"), 0);
  EXPECT_NE(stderr_.find("DISCRETE CHECK FAILED"), std::string::npos) << stderr_;
}

TEST_F(BadInput, CommandLine) {
  EXPECT_EQ(run_tool(kDesign, "--bogus"), 2);  // usage
  const int st = std::system((std::string(HINF_GAINS_TOOL) + " --help >/dev/null").c_str());
  EXPECT_EQ(WEXITSTATUS(st), 0);
  const int st2 = std::system((std::string(HINF_GAINS_TOOL) + " 2>/dev/null").c_str());
  EXPECT_EQ(WEXITSTATUS(st2), 2);  // no design file: usage
  EXPECT_EQ(run_tool(kDesign, "--header /dev/null/t_gains.h"), 2);  // an output that cannot be written
  EXPECT_NE(stderr_.find("cannot write '/dev/null/t_gains.h'"), std::string::npos) << stderr_;
}

TEST_F(BadInput, RhoWeightsPerState) {
  write("design.toml", kDesign);
  const Design d1 = load_design((dir_ / "design.toml").string());
  write("design.toml", replace(kDesign, "rho = 1.0", "rho_weights = [1.0, 1.0, 1.0]"));
  const Design d2 = load_design((dir_ / "design.toml").string());
  write("design.toml", replace(kDesign, "rho = 1.0", "rho_weights = [1.0, 1.0, 30.0]"));
  const Design d3 = load_design((dir_ / "design.toml").string());
  RunOptions o;
  o.dre = false;
  const RunOutputs r1 = run_design(d1, o), r2 = run_design(d2, o), r3 = run_design(d3, o);
  EXPECT_EQ(r1.csv, r2.csv);  // the same weights either way
  EXPECT_NE(r1.csv, r3.csv);  // a heavier speed-error weight changes P
  // Both keys at once, or a wrong count, are errors naming the keys.
  EXPECT_NE(input_error(replace(kDesign, "rho = 1.0", "rho = 1.0\nrho_weights = [1.0, 1.0, 1.0]")).find("exactly one of"), std::string::npos);
  EXPECT_NE(input_error(replace(kDesign, "rho = 1.0", "rho_weights = [1.0, 1.0]")).find("'controller.rho_weights': needs 3 values"), std::string::npos);
}

namespace {
std::string robust_design_text() {
  std::ifstream f(std::string(HINF_SOURCE_DIR) + "/config/designs/robust.toml");
  std::string s(std::istreambuf_iterator<char>(f), {});
  const size_t p = s.find("\"../motors/table1_L3m59.toml\"");
  EXPECT_NE(p, std::string::npos);
  return s.replace(p, std::string("\"../motors/table1_L3m59.toml\"").size(), "\"motor.toml\"");
}
}  // namespace

TEST_F(BadInput, RefinementCapIsAClearErrorAndWritesNothing) {
  // robust.toml needs 253 points for its budget; a cap of 100 cannot be met.
  const std::string base = robust_design_text();
  const std::string d = replace(base, "max_points = 320", "max_points = 100");
  EXPECT_EQ(run_tool(d), 4) << stderr_;  // check failed
  EXPECT_TRUE(out_empty());
  // The message names the file, the key, the interval, the entry and the error.
  for (const char* s : {"design.toml: [grid] interpolation budget 0.001 of range not met", "[grid] max_points = 100",
                        "interval omega_star_radps in [", "entry ", "interpolation error ", "of its range"}) {
    EXPECT_NE(stderr_.find(s), std::string::npos) << s << "\n" << stderr_;
  }
  // The library throws a CheckError with the same text.
  write("design.toml", d);
  try {
    run_design(load_design((dir_ / "design.toml").string()), RunOptions{});
    FAIL() << "max_points = 100 must not be enough";
  } catch (const CheckError& e) {
    EXPECT_NE(std::string(e.what()).find("max_points = 100"), std::string::npos) << e.what();
  }
  // With the file's own cap the same design passes and writes the table.
  EXPECT_EQ(run_tool(base), 0) << stderr_;
  EXPECT_TRUE(fs::exists(dir_ / "out" / "robust_gains.h"));
}

TEST_F(BadInput, RefinementKeys) {
  // A coarser budget needs fewer points; every key is range-checked and named.
  const std::string base = robust_design_text();
  write("design.toml", replace(base, "interp_budget = 1e-3", "interp_budget = 1e-2"));
  const Design coarse = load_design((dir_ / "design.toml").string());
  EXPECT_DOUBLE_EQ(coarse.grid.interp_budget, 1e-2);
  EXPECT_EQ(coarse.grid.max_points, 320);
  EXPECT_EQ(coarse.grid.base.size(), 37U);
  EXPECT_NE(input_error(replace(base, "interp_budget = 1e-3", "interp_budget = 0.0")).find("'grid.interp_budget': must be > 0"), std::string::npos);
  EXPECT_NE(input_error(replace(base, "interp_budget = 1e-3", "interp_budget = 1.5")).find("'grid.interp_budget': must be > 0 and < 1 (got 1.5)"), std::string::npos);
  EXPECT_NE(input_error(replace(base, "max_points = 320", "max_points = 600")).find("'grid.max_points': must be 2..512"), std::string::npos);
  EXPECT_NE(input_error(replace(base, "max_points = 320", "max_points = 20")).find("base grid already has 37 points"), std::string::npos);
  EXPECT_NE(input_error(replace(base, "max_points = 320", "max_points = 3.5")).find("'grid.max_points': expected an integer"), std::string::npos);
  // The running d-axis floor: optional (default 0), never above the holding current.
  EXPECT_NE(input_error(replace(base, "run_current_A = 0.2", "run_current_A = 1.5")).find("'controller.run_current_A': must be <= hold_current_A"), std::string::npos);
  EXPECT_NE(input_error(replace(base, "run_current_A = 0.2", "run_current_A = -0.1")).find("'controller.run_current_A'"), std::string::npos);
  write("design.toml", replace(base, "run_current_A = 0.2", ""));
  EXPECT_DOUBLE_EQ(load_design((dir_ / "design.toml").string()).robust.run_current_A, 0.0);
  // Defaults: budget 1e-3, cap = the firmware format's 512 points.
  EXPECT_EQ(input_error(replace(replace(base, "interp_budget = 1e-3", ""), "max_points = 320", "")), "");
  write("design.toml", replace(replace(base, "interp_budget = 1e-3", ""), "max_points = 320", ""));
  const Design dflt = load_design((dir_ / "design.toml").string());
  EXPECT_DOUBLE_EQ(dflt.grid.interp_budget, 1e-3);
  EXPECT_EQ(dflt.grid.max_points, 512);
  Design refined = coarse;
  refine_design(refined);
  EXPECT_GT(refined.grid.values.size(), 37U);
  EXPECT_LT(refined.grid.values.size(), 253U);  // the 1e-3 budget's count
  EXPECT_TRUE(refined.grid.refined);
}

TEST_F(BadInput, RobustnessAndDesignResistanceKeys) {
  // [robustness] and [controller] design_R_ohm: optional, range-checked, named in the message.
  const std::string base = robust_design_text();
  const std::string box = "[robustness]\nR_scale = [0.8, 1.4]\nL_scale = [0.8, 1.2]\n\n[firmware]";
  const std::string with_box = replace(base, "[firmware]", box);
  write("design.toml", with_box);
  const Design d = load_design((dir_ / "design.toml").string());
  EXPECT_TRUE(d.box.present);
  EXPECT_DOUBLE_EQ(d.box.R_lo, 0.8);
  EXPECT_DOUBLE_EQ(d.box.L_hi, 1.2);
  EXPECT_EQ(d.box.check, "report");  // the default: a design fails its box only when it says require
  EXPECT_DOUBLE_EQ(d.robust.design_R_ohm, d.motor.R_ohm);  // default: the motor's R
  EXPECT_NE(input_error(replace(with_box, "R_scale = [0.8, 1.4]", "R_scale = [1.2, 1.4]")).find("'robustness.R_scale': needs low <= 1 <= high"),
            std::string::npos);
  EXPECT_NE(input_error(replace(with_box, "L_scale = [0.8, 1.2]", "L_scale = [0.8]")).find("'robustness.L_scale': needs 2 values"), std::string::npos);
  EXPECT_NE(input_error(replace(with_box, "L_scale = [0.8, 1.2]", "L_scale = [0.8, 1.2]\nL_hat_band = [1.1, 1.2]"))
                .find("'robustness.L_hat_band': needs low <= 1 <= high"),
            std::string::npos);
  EXPECT_NE(input_error(replace(with_box, "L_scale = [0.8, 1.2]", "L_scale = [0.8, 1.2]\nR_hat_error = 1.5")).find("'robustness.R_hat_error': must be >= 0 and < 1"),
            std::string::npos);
  EXPECT_NE(input_error(replace(with_box, "L_scale = [0.8, 1.2]", "L_scale = [0.8, 1.2]\ncheck = \"maybe\"")).find("'robustness.check'"), std::string::npos);
  EXPECT_NE(input_error(replace(with_box, "L_scale = [0.8, 1.2]", "L_scale = [0.8, 1.2]\nR_scales = [1, 1]")).find("'robustness.R_scales': unknown key"),
            std::string::npos);
  EXPECT_NE(input_error(replace(base, "run_current_A = 0.2", "design_R_ohm = -1.0\nrun_current_A = 0.2")).find("'controller.design_R_ohm': must be >= 0"),
            std::string::npos);
  // [adapt] stop_hold_A: 0 (the default) is hold_current_A; otherwise not below it.
  const std::string with_adapt = replace(base, "[firmware]", "[adapt]\nstop_hold_A = 0.5\n\n[firmware]");
  EXPECT_NE(input_error(with_adapt).find("'adapt.stop_hold_A': must be 0 or >= hold_current_A (1)"), std::string::npos);
  write("design.toml", replace(base, "[firmware]", "[adapt]\n\n[firmware]"));
  const Design a = load_design((dir_ / "design.toml").string());
  const auto stop = std::find_if(a.adapt.constants.begin(), a.adapt.constants.end(), [](const auto& c) { return c.first == "stop_hold_A"; });
  ASSERT_NE(stop, a.adapt.constants.end());
  EXPECT_DOUBLE_EQ(stop->second, a.robust.hold_current_A);
}

TEST_F(BadInput, RequireRefusesADesignOutsideItsDeclaredBox) {
  // robust.toml tolerates its own resistance and inductance within a few percent only (the report's
  // "Largest range tolerated"): declaring issue 16's box with check = "require" refuses it, names
  // the box and writes nothing; with "report" the same design passes with a warning.
  const std::string box = "[robustness]\nR_scale = [0.8, 1.4]\nL_scale = [0.8, 1.2]\ncheck = \"require\"\n\n[firmware]";
  const std::string req = replace(robust_design_text(), "[firmware]", box);
  EXPECT_EQ(run_tool(req), 4) << stderr_;  // check failed
  EXPECT_TRUE(out_empty());
  EXPECT_NE(stderr_.find("UNSTABLE in the declared [robustness] box"), std::string::npos) << stderr_;
  EXPECT_EQ(run_tool(replace(req, "check = \"require\"", "check = \"report\"")), 0) << stderr_;
  EXPECT_NE(stderr_.find("ROBUSTNESS CHECK FAILED (reported)"), std::string::npos) << stderr_;
}
