// Every reader of a config file kind gives the same message for the same mistake: per kind, a
// table of bad inputs (unknown key next to a missing one, missing key, out of range, wrong type,
// old unit spelling, a combination of keys) -> the exact message, checked through every program
// that reads that kind, as a library call and as the program's stderr (exit status 2).
//   motor:    load_motor, load_scenario, load_design, hinf_config header, hil run, hinf_gains
//   board:    load_board, load_scenario, hinf_config header, hil run
//   design:   load_design, hinf_gains
//   scenario: load_scenario, hil run
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <vector>

#include "config/board.h"
#include "config/motor.h"
#include "design.h"
#include "sim/config.h"

namespace {

namespace fs = std::filesystem;

const char* kMotor = R"([motor]
name = "t"
R_ohm = 4.3
L_H = 3.59e-3
phi_Wb = 24.5e-3
pole_pairs = 1
F_Nms = 0.157e-3
J_kgm2 = 1.1e-6
)";

const char* kBoard = R"([board]
name = "t"
[timer]
f_timer_Hz = 170e6
f_pwm_Hz = 20e3
dead_time_ns = 500
update_event = "peak"
[adc]
bits = 12
vref_V = 3.3
conversion_delay_ns = 1500
[current_sense]
shunt_ohm = 0.33
amp_gain = 2.5
amp_offset_V = 1.65
[bus_sense]
divider = 0.052
[limits]
v_bus_nominal_V = 48.0
v_bus_max_V = 52.0
v_bus_min_V = 10.0
i_trip_A = 1.9
i_max_A = 1.6
[protection]
hardware_overcurrent = true
speed_max_rpm = 6000
overspeed_rpm = 7500
regen_limit_start_V = 49.5
regen_limit_full_V = 51.5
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

const char* kScenario = R"([scenario]
name = "t"
duration_s = 1.0
motor = "motor.toml"
board = "board.toml"
seed = 3
[reference]
profile = "constant"
unit = "rpm"
value = 100.0
[[fault]]
kind = "open_phase"
t_s = 0.5
phase = "a"
)";

struct Case {
  std::string from, to;  // the mistake: the first `from` of the good file replaced by `to`
  std::string message;   // {FILE}: the file's path
};

class Readers : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("hinf_config_readers_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    write("motor.toml", kMotor);
    write("board.toml", kBoard);
    write("design.toml", kDesign);
    write("scenario.toml", kScenario);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string file(const std::string& name) const { return (dir_ / name).string(); }
  void write(const std::string& name, const std::string& text) const { std::ofstream(dir_ / name) << text; }

  // The ConfigError message of a library call ("" if it does not throw).
  static std::string error_of(const std::function<void()>& f) {
    try {
      f();
    } catch (const hinf::config::ConfigError& e) {
      return e.what();
    }
    return "";
  }
  // A program's message: its stderr without the "<program>: error: " prefix; exit status 2.
  std::string program_error(const std::string& program, const std::string& args) const {
    const std::string err = file("stderr.txt");
    const int st = std::system((std::string(program) + " " + args + " >/dev/null 2>" + err).c_str());
    std::ifstream f(err);
    std::string text((std::istreambuf_iterator<char>(f)), {});
    const std::string name = fs::path(program).filename().string() + ": error: ";
    EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 2) << program << " " << args << ": exit status " << st << "\n" << text;
    if (text.rfind(name, 0) != 0 || text.empty() || text.back() != '\n') return "(not '" + name + "MESSAGE\\n'): " + text;
    return text.substr(name.size(), text.size() - name.size() - 1);
  }

  using Reader = std::pair<std::string, std::function<std::string()>>;
  std::vector<Reader> motor_readers() const {
    const std::string m = file("motor.toml");
    return {{"load_motor", [=] { return error_of([&] { hinf::config::load_motor(m); }); }},
            {"load_scenario", [=] { return error_of([&] { hinf::sim::load_scenario(file("scenario.toml")); }); }},
            {"load_design", [=] { return error_of([&] { hinf::gains::load_design(file("design.toml")); }); }},
            {"hinf_config", [=] { return program_error(HINF_CONFIG_TOOL, "header motor " + m + " " + file("out.h")); }},
            {"hil", [=] { return program_error(HINF_HIL, "run " + file("scenario.toml") + " --out " + file("run")); }},
            {"hinf_gains", [=] { return program_error(HINF_GAINS_TOOL, file("design.toml") + " --out-dir " + file("out")); }}};
  }
  std::vector<Reader> board_readers() const {
    const std::string b = file("board.toml");
    return {{"load_board", [=] { return error_of([&] { hinf::config::load_board(b); }); }},
            {"load_scenario", [=] { return error_of([&] { hinf::sim::load_scenario(file("scenario.toml")); }); }},
            {"hinf_config", [=] { return program_error(HINF_CONFIG_TOOL, "header board " + b + " " + file("out.h")); }},
            {"hil", [=] { return program_error(HINF_HIL, "run " + file("scenario.toml") + " --out " + file("run")); }}};
  }
  std::vector<Reader> design_readers() const {
    return {{"load_design", [=] { return error_of([&] { hinf::gains::load_design(file("design.toml")); }); }},
            {"hinf_gains", [=] { return program_error(HINF_GAINS_TOOL, file("design.toml") + " --out-dir " + file("out")); }}};
  }
  std::vector<Reader> scenario_readers() const {
    return {{"load_scenario", [=] { return error_of([&] { hinf::sim::load_scenario(file("scenario.toml")); }); }},
            {"hil", [=] { return program_error(HINF_HIL, "run " + file("scenario.toml") + " --out " + file("run")); }}};
  }

  void check(const std::string& name, const char* good, const std::vector<Case>& cases, const std::vector<Reader>& readers) const {
    for (const Case& c : cases) {
      std::string text = good;
      const std::size_t p = text.find(c.from);
      ASSERT_NE(p, std::string::npos) << c.from;
      write(name, text.replace(p, c.from.size(), c.to));
      std::string expected = c.message;
      for (std::size_t q; (q = expected.find("{FILE}")) != std::string::npos;) expected.replace(q, 6, file(name));
      for (const auto& [reader, run] : readers) EXPECT_EQ(run(), expected) << reader << ", " << name << ": '" << c.to << "'";
    }
    write(name, good);
  }

  fs::path dir_;
};

TEST_F(Readers, GoodFilesLoadEverywhere) {
  EXPECT_EQ(error_of([&] { hinf::config::load_motor(file("motor.toml")); }), "");
  EXPECT_EQ(error_of([&] { hinf::config::load_board(file("board.toml")); }), "");
  EXPECT_EQ(error_of([&] { hinf::gains::load_design(file("design.toml")); }), "");
  EXPECT_EQ(error_of([&] { hinf::sim::load_scenario(file("scenario.toml")); }), "");
  const int st = std::system((std::string(HINF_CONFIG_TOOL) + " header motor " + file("motor.toml") + " " + file("m.h")).c_str());
  EXPECT_EQ(st, 0);
  EXPECT_TRUE(fs::exists(file("m.h")));
}

TEST_F(Readers, Motor) {
  check("motor.toml", kMotor,
        {{"L_H = 3.59e-3", "L_h = 3.59e-3",
          "{FILE}:1: key 'motor.L_H': missing (required: stator inductance; a number > 0 and <= 10 H)\n"
          "{FILE}:4: key 'motor.L_h': unknown key (did you mean 'L_H'?)"},
         {"J_kgm2 = 1.1e-6\n", "", "{FILE}:1: key 'motor.J_kgm2': missing (required: rotor inertia; a number > 0 and <= 100 kg m^2)"},
         {"L_H = 3.59e-3", "L_H = 1e30", "{FILE}:4: key 'motor.L_H': must be > 0 and <= 10 H (got 1e+30)"},
         {"pole_pairs = 1", "pole_pairs = 65", "{FILE}:6: key 'motor.pole_pairs': must be 1..64 (got 65)"},
         {"F_Nms = 0.157e-3", "F_Nms = 0", "{FILE}:7: key 'motor.F_Nms': must be > 0 and <= 10 N m s (got 0)"},
         {"pole_pairs = 1", "pole_pairs = 1.5", "{FILE}:6: key 'motor.pole_pairs': expected an integer (got a floating-point number)"},
         {"R_ohm = 4.3", "R_ohm = \"4.3\"", "{FILE}:3: key 'motor.R_ohm': expected a number (got a string)"},
         {"[motor]", "[motr]",
          "{FILE}: missing section [motor] (the motor (surface PMSM, Ld = Lq))\n"
          "{FILE}:1: unknown section [motr] (did you mean [motor]?)"}},
        motor_readers());
}

TEST_F(Readers, Board) {
  check("board.toml", kBoard,
        {{"bits = 12", "bit = 12",
          "{FILE}:8: key 'adc.bits': missing (required: ADC resolution; an integer 8..16)\n"
          "{FILE}:9: key 'adc.bit': unknown key (did you mean 'bits'?)"},
         {"v_bus_min_V = 10.0\n", "", "{FILE}:18: key 'limits.v_bus_min_V': missing (required: undervoltage limit; a number >= 0 and <= 1000 V)"},
         {"f_pwm_Hz = 20e3", "f_pwm_Hz = 2e12", "{FILE}:5: key 'timer.f_pwm_Hz': must be > 0 and <= 1e+06 Hz (got 2e+12)"},
         {"bits = 12", "bits = \"12\"", "{FILE}:9: key 'adc.bits': expected an integer (got a string)"},
         {"update_event = \"peak\"", "update_event = \"valey\"",
          "{FILE}:7: key 'timer.update_event': unknown value 'valey' (expected 'peak' or 'valley')"},
         {"dead_time_ns = 500", "dead_time_ns = 5000", "{FILE}:6: key 'timer.dead_time_ns': must be < 5 % of the PWM period (2500 ns)"},
         {"i_trip_A = 1.9", "i_trip_A = 2.5", "{FILE}:22: key 'limits.i_trip_A': must be below the measurable range 2 A"},
         {"overspeed_rpm = 7500", "overspeed_rpm = 5000", "{FILE}:27: key 'protection.overspeed_rpm': must be above speed_max_rpm (6000 rpm)"},
         {"regen_limit_full_V = 51.5", "regen_limit_full_V = 53",
          "{FILE}:29: key 'protection.regen_limit_full_V': must satisfy regen_limit_start_V < full < limits.v_bus_max_V (52 V)"},
         {"regen_limit_start_V = 49.5", "regen_limit_start_V = 47",
          "{FILE}:28: key 'protection.regen_limit_start_V': must be above limits.v_bus_nominal_V (48 V)"}},
        board_readers());
}

TEST_F(Readers, Design) {
  check("design.toml", kDesign,
        {{"gamma = 1e7", "gama = 1e7",
          "{FILE}:5: key 'controller.gamma': missing (required: attenuation level gamma; a number > 0)\n"
          "{FILE}:6: key 'controller.gama': unknown key (did you mean 'gamma'?)"},
         {"epsilon = 1e4\n", "", "{FILE}:5: key 'controller.epsilon': missing (required: epsilon of the Riccati equation (24); a number >= 0)"},
         {"f_sample_Hz = 20000", "f_sample_Hz = 2e12", "{FILE}:21: key 'firmware.f_sample_Hz': must be >= 1000 and <= 1e+06 Hz (got 2e+12)"},
         {"kd_radps = 8e3", "kd_radps = \"fast\"", "{FILE}:9: key 'controller.kd_radps': expected a number (got a string)"},
         {"unit = \"rpm\"", "unit = \"rad_s\"",
          "{FILE}:12: key 'reference.unit': 'rad_s' is no longer accepted: write 'rad/s' (one spelling of each unit in every file)"},
         {"rho = 1.0", "rho = 1.0\nq_ab = 1.0",
          "{FILE}:8: key 'controller.q_ab': unknown key for design.family = 'paper' (allowed: gamma, epsilon, kd_radps, kq_radps, rho, rho_weights)"},
         {"points = 9", "points = 9\nmargin = 0.1",
          "{FILE}:15: [grid]: needs exactly one way to give the grid: min, max, points (uniform); edges, steps (piecewise "
          "uniform); or from_reference, margin, points (spanning the reference)"}},
        design_readers());
}

TEST_F(Readers, Scenario) {
  check("scenario.toml", kScenario,
        {{"seed = 3", "sed = 3", "{FILE}:6: key 'scenario.sed': unknown key (did you mean 'seed'?)"},
         {"duration_s = 1.0\n", "", "{FILE}:1: key 'scenario.duration_s': missing (required: emulated time; a number > 0 and <= 3600 s)"},
         {"duration_s = 1.0", "duration_s = 1e5", "{FILE}:3: key 'scenario.duration_s': must be > 0 and <= 3600 s (got 100000)"},
         {"seed = 3", "seed = \"x\"", "{FILE}:6: key 'scenario.seed': expected an integer (got a string)"},
         {"unit = \"rpm\"", "unit = \"rad_s\"",
          "{FILE}:9: key 'reference.unit': 'rad_s' is no longer accepted: write 'rad/s' (one spelling of each unit in every file)"},
         {"phase = \"a\"\n", "", "{FILE}:11: key 'fault.phase': missing (required: the phase; one of 'a', 'b', 'c')"},
         {"phase = \"a\"", "phase = \"a\"\nbit = 3", "{FILE}:15: key 'fault.bit': unknown key for kind = 'open_phase' (allowed: kind, t_s, phase)"},
         {"t_s = 0.5", "t_s = 2.0", "{FILE}:13: key 'fault.t_s': must be before the end of the run (scenario.duration_s = 1 s)"},
         {"phase = \"a\"", "phase = \"a\"\n[expect]\nfault = 3",
          "{FILE}:16: key 'expect.fault': expected a string or a non-empty array of strings (got an integer)"}},
        scenario_readers());
}

// Every shipped file loads with its kind's loader.
TEST(ShippedFiles, Load) {
  const fs::path cfg = fs::path(HINF_SOURCE_DIR) / "config";
  int n = 0;
  for (const auto& e : fs::recursive_directory_iterator(cfg)) {
    if (e.path().extension() != ".toml") continue;
    // the folder under config/ names the kind (scenarios/faults, scenarios/examples are scenarios)
    const std::string kind = e.path().lexically_relative(cfg).begin()->string();
    const std::string p = e.path().string();
    try {
      if (kind == "motors") hinf::config::load_motor(p);
      else if (kind == "boards") hinf::config::load_board(p);
      else if (kind == "designs") hinf::gains::load_design(p);
      else if (kind == "scenarios") hinf::sim::load_scenario(p);
      else ADD_FAILURE() << "no loader for " << p;
    } catch (const hinf::config::ConfigError& err) {
      ADD_FAILURE() << err.what();
    }
    ++n;
  }
  EXPECT_GE(n, 30);
}

}  // namespace
