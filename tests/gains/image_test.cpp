// The run-time table image (tools/hinf_gains/src/image.h) and the motor check against the
// firmware's fixed-point paths (firmware/control/motor_limits.h), through the tool as a user runs it.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "control/gain_table.h"
#include "control/motor_limits.h"
#include "image.h"
#include "util/crc32.h"

namespace hinf::gains {
namespace {

namespace fs = std::filesystem;

std::string src(const char* rel) { return std::string(HINF_SOURCE_DIR) + "/" + rel; }

struct ToolRun {
  int rc;
  std::string err;
};
ToolRun tool(const std::string& args) {
  const std::string errf = (fs::path(::testing::TempDir()) / "hg_err.txt").string();
  const int st = std::system((std::string(HINF_GAINS_TOOL) + " " + args + " 2>" + errf + " >/dev/null").c_str());
  std::ifstream f(errf);
  return ToolRun{WEXITSTATUS(st), std::string(std::istreambuf_iterator<char>(f), {})};
}
std::string motor_file(const char* name, double R, double L, double phi, int p, double J) {
  const std::string f = (fs::path(::testing::TempDir()) / (std::string(name) + ".toml")).string();
  std::ofstream o(f);
  o << "[motor]\nname = \"" << name << "\"\nR_ohm = " << R << "\nL_H = " << L << "\nphi_Wb = " << phi << "\npole_pairs = " << p
    << "\nF_Nms = 0.157e-3\nJ_kgm2 = " << J << "\n";
  return f;
}
std::uint32_t u32(const std::vector<std::uint8_t>& b, std::size_t at) {
  return std::uint32_t{b[at]} | std::uint32_t{b[at + 1]} << 8 | std::uint32_t{b[at + 2]} << 16 | std::uint32_t{b[at + 3]} << 24;
}

TEST(MotorLimits, DefaultMotorFitsAndTheIssuesSecondMotorNamesLAndItsRange) {
  const std::string out = (fs::path(::testing::TempDir()) / "img_second").string();
  // the issue's second motor: 1.5 mH with 7 pole pairs is below what the feedforward's fast path holds
  const ToolRun r = tool(src("config/designs/robust.toml") + " --motor " + motor_file("second", 5.5, 1.5e-3, 5e-3, 7, 1.2e-5) +
                     " -o " + out + " -q --no-dre");
  EXPECT_EQ(r.rc, 4) << r.err;
  EXPECT_NE(r.err.find("L_H = 0.0015 H"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("hold L_H in ["), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(fs::path(out) / "robust_gains.bin")) << "nothing written when the check fails";
  // a motor inside the range passes the same check
  EXPECT_TRUE(ctl::motor_fit(ctl::FeedforwardParams{4.3, 3.59e-3, 24.5e-3, 0.157e-3, 1.1e-6, 1.5 * 24.5e-3, 1, 4.001, 63.46}, 20e3).ok);
  EXPECT_FALSE(ctl::motor_fit(ctl::FeedforwardParams{4.3, 3.59e-3, 24.5e-3, 0.157e-3, -1.0, 1.5 * 24.5e-3, 1, 4.001, 63.46}, 20e3).ok);
}

// robust_adapt's law adds a bound of its own: its R estimate's clamp r_max R in Q1.31 of
// V_base / I_base (control/adapt_law.cpp). A motor that passes the common check but not this one
// (8.6 ohm: 2.5 x 8.6 = 21.5 ohm above 0.99 x 15.9) is refused by the tool, naming R and r_max,
// instead of by the firmware build's static_assert; robust takes the same motor.
TEST(MotorLimits, RobustAdaptRefusesAMotorItsRClampCannotHoldAndNamesTheRange) {
  const std::string m = motor_file("r8p6", 8.6, 10.8e-3, 14.7e-3, 1, 0.33e-6);
  const std::string out = (fs::path(::testing::TempDir()) / "img_r8p6").string();
  const ToolRun r = tool(src("config/designs/robust_adapt.toml") + " --motor " + m + " -o " + out + " -q --no-dre");
  EXPECT_EQ(r.rc, 4) << r.err;
  EXPECT_NE(r.err.find("R_ohm = 8.6 ohm"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("[adapt] r_max = 2.5"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("hold R_ohm below 6.28"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(fs::path(out) / "robust_adapt_gains.bin")) << "nothing written when the check fails";
  const ToolRun ok = tool(src("config/designs/robust.toml") + " --motor " + m + " -o " + out + " -q --no-dre");
  EXPECT_EQ(ok.rc, 0) << ok.err;
}

// The law's injection is a table over whole PWM periods: a frequency that does not divide the
// PWM rate is refused by the tool, naming the key, instead of by the firmware build.
TEST(MotorLimits, RobustAdaptRefusesAnInjectionFrequencyThatIsNotWholePeriods) {
  std::ifstream in(src("config/designs/robust_adapt.toml"));
  std::string text((std::istreambuf_iterator<char>(in)), {});
  const std::string key = "r_inj_Hz = 200";
  ASSERT_NE(text.find(key), std::string::npos);
  text.replace(text.find(key), key.size(), "r_inj_Hz = 300");
  std::string::size_type at = text.find("motor = \"../motors/");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, std::string("motor = \"../motors/").size(), "motor = \"" + src("config/motors/"));
  const std::string f = (fs::path(::testing::TempDir()) / "adapt_300Hz.toml").string();
  std::ofstream(f) << text;
  const ToolRun r = tool(f + " -o " + (fs::path(::testing::TempDir()) / "img_300Hz").string() + " -q --no-dre");
  EXPECT_EQ(r.rc, 4) << r.err;
  EXPECT_NE(r.err.find("[adapt] r_inj_Hz = 300 must divide the board's PWM frequency 20000 Hz"), std::string::npos) << r.err;
}

TEST(TableImage, HeaderSizesAndCrcAsDocumented) {
  const std::string out = (fs::path(::testing::TempDir()) / "img_robust").string();
  const ToolRun r = tool(src("config/designs/robust.toml") + " -o " + out + " -q --no-dre");
  ASSERT_EQ(r.rc, 0) << r.err;
  std::ifstream f(fs::path(out) / "robust_gains.bin", std::ios::binary);
  const std::vector<std::uint8_t> b((std::istreambuf_iterator<char>(f)), {});
  ASSERT_GT(b.size(), std::size_t{kImageHeaderBytes} + kImageCoeffBytes + 4U);
  EXPECT_EQ(u32(b, 0), kImageMagic);
  EXPECT_EQ(b[4] | b[5] << 8, kImageFormatVersion);
  EXPECT_EQ(b[6] | b[7] << 8, kImageHeaderBytes);
  EXPECT_EQ(u32(b, 8), b.size());
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(&b[12])), "robust");
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(&b[44])), "table1-L3.59mH");
  EXPECT_EQ(u32(b, 76), 4300000U);  // R in micro-ohm
  EXPECT_EQ(u32(b, 80), 3590000U);  // L in nH
  EXPECT_EQ(b[100], 1U);            // pole pairs
  EXPECT_EQ(u32(b, 104), 20000U);   // f_pwm
  // the whole-image CRC, and the gain table's own (the payload serialisation of gain_table.h)
  EXPECT_EQ(u32(b, b.size() - 4), util::crc32(b.data(), b.size() - 4));
  const std::size_t t0 = kImageHeaderBytes + kImageCoeffBytes;
  EXPECT_EQ(u32(b, t0), ctl::kGainTableFormatVersion);
  std::uint32_t c = util::kCrc32Init;
  for (std::size_t k = t0; k < b.size() - 8; ++k) c = util::crc32_update(c, b[k]);
  EXPECT_EQ(util::crc32_final(c), u32(b, b.size() - 8));
  // one flipped bit anywhere breaks the image CRC
  std::vector<std::uint8_t> bad = b;
  bad[t0 + 100] ^= 0x10U;
  EXPECT_NE(u32(bad, bad.size() - 4), util::crc32(bad.data(), bad.size() - 4));
  // the coefficient block holds what motor_coeffs builds, and coeffs_fit (integer) accepts it
  const ctl::MotorCoeffs mc = ctl::motor_coeffs(ctl::FeedforwardParams{4.3, 3.59e-3, 24.5e-3, 0.157e-3, 1.1e-6, 1.5 * 24.5e-3, 1,
                                                                       4096 * 3.3 / 4095 / (2.5 * 0.33), 4096 * 3.3 / 4095 / 0.052},
                                                20e3);
  EXPECT_EQ(static_cast<std::int32_t>(u32(b, kImageHeaderBytes + 4 * 8)), mc.ff.v_per_i.m);
  EXPECT_EQ(u32(b, kImageHeaderBytes + 4 * 8 + 4), mc.ff.v_per_i.shift);
  EXPECT_TRUE(ctl::coeffs_fit(mc).ok);
}

}  // namespace
}  // namespace hinf::gains
