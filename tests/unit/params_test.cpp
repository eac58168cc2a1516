// Named parameters (firmware/app/params.*) and the record store under them
// (firmware/app/record_store.*) on the fake HAL with the host NV back end (hal/host/nv_host.cpp):
// the console's get/set/params/save, boot with absent, valid and corrupted records, and a power
// cut at every operation of a save, after which the previous values must come back.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "app/app_state.h"
#include "app/params.h"
#include "app/record_store.h"
#include "board/board_config.h"
#include "build_info/build_info.h"
#include "drive/tables_check.h"
#include "motor/motor_config.h"
#include "fake_hal.h"
#include "hal/nv.h"
#include "hal_host/nv.h"

namespace {

namespace app = hinf::app;
namespace nv = hinf::app::nv;
namespace host = hinf::hal::host;
using app::DriveState;

std::vector<std::string> cmd(const std::string& line) {
  fake_hal::send(line);
  app::background();
  return fake_hal::take_lines();
}
// A reboot: the application starts again over the same flash; returns its boot lines.
std::vector<std::string> reboot() {
  fake_hal::take_lines();
  app::init();
  return fake_hal::take_lines();
}
std::int32_t value(const char* name) { return app::params::get(app::app(), static_cast<std::size_t>(app::params::find(name))); }

// Two different sets of settable values (counts of each parameter's unit).
struct Set {
  std::string accel, jerk, speed, dz, keep, dt;
};
const Set kA{"500", "20000", "300", "0.25", "1.5", "off"};
const Set kB{"1234.5", "777", "150.5", "0.125", "0.02", "on"};
void apply(const Set& s) {
  for (const auto& [n, v] : std::vector<std::pair<std::string, std::string>>{
           {"accel_max", s.accel}, {"jerk_max", s.jerk}, {"speed_max", s.speed}, {"deadzone_comp", s.dz},
           {"keepalive_timeout", s.keep}, {"deadtime_comp", s.dt}}) {
    const auto r = cmd("set " + n + " " + v);
    ASSERT_EQ(r.size(), 1U);
    ASSERT_EQ(r[0].rfind("ok set " + n, 0), 0U) << r[0];
  }
}
void expect_set(const Set& s) {
  const auto g = [](const char* n) { return cmd(std::string("get ") + n).at(0); };
  EXPECT_EQ(g("accel_max"), "ok get accel_max " + (s.accel == "500" ? std::string("500.0") : "1234.5") + " rad/s^2");
  EXPECT_EQ(g("jerk_max"), "ok get jerk_max " + s.jerk + " rad/s^3");
  EXPECT_EQ(g("speed_max"), "ok get speed_max " + (s.speed == "300" ? std::string("300.0") : "150.5") + " rad/s");
  EXPECT_EQ(g("deadzone_comp"), "ok get deadzone_comp " + (s.dz == "0.25" ? std::string("0.250") : "0.125") + " V");
  EXPECT_EQ(g("keepalive_timeout"), "ok get keepalive_timeout " + (s.keep == "1.5" ? std::string("1.500") : "0.020") + " s");
  EXPECT_EQ(g("deadtime_comp"), "ok get deadtime_comp " + s.dt);
}

class Params : public ::testing::Test {
 protected:
  void SetUp() override {
    fake_hal::reset();  // erased flash
    boot = reboot();
  }
  std::vector<std::string> boot;
};

TEST_F(Params, AbsentRecordBootsWithTheDefaultsAndSaysSo) {
  ASSERT_FALSE(boot.empty());
  EXPECT_EQ(boot[0], "params: no valid saved parameters (copy 0 erased, copy 1 erased); defaults in force");
  // every parameter's table default is the firmware's own power-on setting
  for (std::size_t k = 0; k < app::params::count(); ++k) {
    EXPECT_EQ(app::params::get(app::app(), k), app::params::def(k).def) << app::params::def(k).name;
  }
}

TEST_F(Params, SetGetAndTheListingUseSiUnitsAndCheckTheRange) {
  EXPECT_EQ(cmd("get accel_max").at(0), "ok get accel_max 1000.0 rad/s^2");
  EXPECT_EQ(cmd("set accel_max 250.05").at(0), "ok set accel_max 250.1 rad/s^2");  // resolution 0.1 (rounded)
  EXPECT_EQ(app::app().limits.a_max_Q12_radps2, (2501 * 4096 + 5) / 10);             // Q19.12 of 250.1, rounded
  EXPECT_EQ(cmd("set accel_max 1e9").at(0), "err set accel_max: '1e9' is not in [0.1, 524287.0] rad/s^2");
  EXPECT_EQ(cmd("set accel_max 0").at(0), "err set accel_max: '0' is not in [0.1, 524287.0] rad/s^2");
  EXPECT_EQ(cmd("set accel_max fast").at(0), "err set accel_max: 'fast' is not in [0.1, 524287.0] rad/s^2");
  EXPECT_EQ(value("accel_max"), 2501) << "a refused value changes nothing";
  EXPECT_EQ(cmd("set nonesuch 1").at(0), "err set: unknown parameter 'nonesuch' (names: 'params')");
  EXPECT_EQ(cmd("get").at(0), "err get: expected 'get NAME' (names: 'params')");
  EXPECT_EQ(cmd("set current_max 3").at(0), "err set current_max: read-only (1.600 A, fixed by the build)");
  EXPECT_EQ(cmd("set deadtime_comp maybe").at(0), "err set deadtime_comp: 'maybe' is not in on|off");
  EXPECT_EQ(cmd("set telemetry_rate 300").at(0), "ok set telemetry_rate 298.5 Hz") << "every 67 periods at 20 kHz";
  EXPECT_EQ(app::app().frames.decimation.load(), 67U);
  EXPECT_EQ(cmd("set telemetry_rate 0").at(0), "ok set telemetry_rate 0.0 Hz");
  EXPECT_EQ(cmd("set keepalive_timeout 0.02").at(0), "ok set keepalive_timeout 0.020 s");
  EXPECT_EQ(cmd("keepalive 0").at(0), "ok keepalive 0 (off)");
  EXPECT_EQ(cmd("get keepalive_timeout").at(0), "ok get keepalive_timeout 0.000 s") << "the console command and the parameter are one setting";
  EXPECT_EQ(cmd("deadzone_comp 0.3").at(0), "ok deadzone_comp 300 mV");
  EXPECT_EQ(cmd("get deadzone_comp").at(0), "ok get deadzone_comp 0.300 V");
  // speed_max limits the speed commands
  EXPECT_EQ(cmd("set speed_max 100").at(0), "ok set speed_max 100.0 rad/s");
  EXPECT_EQ(cmd("speed rad_s 150").at(0), "err speed: |speed| above speed_max = 100.0 rad/s ('set speed_max ...')");
  EXPECT_EQ(cmd("ref constant rad_s -101").at(0), "err ref constant: |speed| above speed_max = 100.0 rad/s ('set speed_max ...')");
  EXPECT_EQ(cmd("speed rad_s 99").at(0), "ok speed");
  const auto list = cmd("params");
  ASSERT_EQ(list.size(), app::params::count() + 1U);
  EXPECT_EQ(list[1].rfind("param accel_max = 250.1 rad/s^2  range [0.1, 524287.0] rad/s^2  default 1000.0 rad/s^2  idle-only  # ", 0), 0U)
      << list[1];
  EXPECT_EQ(list.back(), "ok params " + std::to_string(app::params::count()));
}

TEST_F(Params, IdleOnlyParametersAndSaveAreRefusedWhileTheDriveIsActive) {
  ASSERT_EQ(cmd("ref zero").at(0), "ok ref zero");
  ASSERT_EQ(cmd("run").at(0), "ok run");
  app::isr_adc_eoc();
  ASSERT_EQ(static_cast<DriveState>(app::app().drive.shared.state_published.load()), DriveState::offset_cal);
  EXPECT_EQ(cmd("set deadtime_comp off").at(0), "err set deadtime_comp: drive is offset_cal; send 'stop' first");
  EXPECT_EQ(cmd("set speed_max 50").at(0), "ok set speed_max 50.0 rad/s") << "not idle-only";
  EXPECT_EQ(cmd("save").at(0), "err save: drive is offset_cal (flash writes only while idle; send 'stop' first)");
  EXPECT_EQ(host::nv_ops(), 0U) << "nothing written";
}

TEST_F(Params, SavedValuesComeBackAfterAReboot) {
  apply(kA);
  EXPECT_EQ(cmd("save").at(0), "ok save (flash copy 0, seq 1, 68 bytes)");
  apply(kB);
  EXPECT_EQ(cmd("save").at(0), "ok save (flash copy 1, seq 2, 68 bytes)");
  const auto b = reboot();
  ASSERT_FALSE(b.empty());
  EXPECT_EQ(b[0], "params: 8 saved parameters loaded (flash copy 1, seq 2)");
  expect_set(kB);
  EXPECT_FALSE(app::app().drive.cfg.deadtime_comp == false);
  // a boot command still overrides a saved value (init loads before the command batch)
  fake_hal::send("set jerk_max 5");
  reboot();
  EXPECT_EQ(value("jerk_max"), 5);
}

// The power fails at each erase / double-word program of a save in turn: after the reboot the
// previous values are back (or, only once the header's last double word is written, the new ones).
TEST_F(Params, PowerCutAtEveryStepOfASaveKeepsThePreviousValues) {
  apply(kA);
  ASSERT_EQ(cmd("save").at(0), "ok save (flash copy 0, seq 1, 68 bytes)");
  const std::vector<std::uint8_t> saved_a = host::nv_image();
  // a complete save of B, to count its operations (erase + payload + header double words)
  apply(kB);
  const std::uint64_t before = host::nv_ops();
  ASSERT_EQ(cmd("save").at(0), "ok save (flash copy 1, seq 2, 68 bytes)");
  const std::uint64_t n_ops = host::nv_ops() - before;
  EXPECT_EQ(n_ops, 1U + 9U + 3U) << "one page erase, 9 payload double words (8 entries, 68 bytes, padded), 3 header double words";
  for (std::uint64_t cut = 0; cut < n_ops; ++cut) {
    host::nv_image() = saved_a;
    host::nv_power_on();
    reboot();
    expect_set(kA);
    apply(kB);
    host::nv_cut_power_after(cut);
    const auto r = cmd("save");
    EXPECT_TRUE(host::nv_power_failed()) << "cut " << cut;
    EXPECT_EQ(r.at(0), "err save: flash erase/program failed; the previous record is kept") << "cut " << cut;
    host::nv_power_on();  // power back: boot over whatever the cut left
    const auto b = reboot();
    ASSERT_FALSE(b.empty());
    EXPECT_EQ(b[0], "params: 8 saved parameters loaded (flash copy 0, seq 1)") << "cut at operation " << cut;
    expect_set(kA);
  }
  // the same cut on the very first save: no record before, so the defaults (and a message)
  fake_hal::reset();
  reboot();
  apply(kA);
  host::nv_cut_power_after(5U);
  EXPECT_EQ(cmd("save").at(0), "err save: flash erase/program failed; the previous record is kept");
  host::nv_power_on();
  const auto b = reboot();
  EXPECT_EQ(b.at(0), "params: no valid saved parameters (copy 0 interrupted write, copy 1 erased); defaults in force");
  EXPECT_EQ(value("accel_max"), 10000);
}

TEST_F(Params, CorruptedCopiesFallBackToTheOtherCopyThenToTheDefaults) {
  apply(kA);
  ASSERT_EQ(cmd("save").at(0).rfind("ok save (flash copy 0, seq 1", 0), 0U);
  apply(kB);
  ASSERT_EQ(cmd("save").at(0).rfind("ok save (flash copy 1, seq 2", 0), 0U);
  auto& img = host::nv_image();
  img[hinf::hal::kNvPageBytes + nv::kHeaderBytes + 9U] ^= 0x10U;  // a payload bit of the newer copy (B)
  auto b = reboot();
  EXPECT_EQ(b.at(0), "params: 8 saved parameters loaded (flash copy 0, seq 1)");
  expect_set(kA);
  img[3] ^= 0x01U;  // the older copy's magic
  b = reboot();
  EXPECT_EQ(b.at(0), "params: no valid saved parameters (copy 0 bad header, copy 1 payload CRC mismatch); defaults in force");
  EXPECT_EQ(value("accel_max"), 10000);
  EXPECT_EQ(value("deadtime_comp"), 1);
  // a save after that writes a fresh record over the older (here: both invalid -> copy 0)
  apply(kB);
  EXPECT_EQ(cmd("save").at(0), "ok save (flash copy 0, seq 1, 68 bytes)");
}

// A valid record with values this firmware does not take: each one named, the rest loaded.
TEST_F(Params, SavedValuesOutsideTheRangeOrUnknownAreNamedAndSkipped) {
  const std::uint8_t rec[] = {1, 0, 3, 0,                  // format 1, three entries
                              2, 0, 0, 0, 0, 0, 0, 0,      // accel_max = 0: below its range
                              99, 0, 0, 0, 1, 0, 0, 0,     // id 99: unknown
                              3, 0, 0, 0, 0x10, 0x27, 0, 0};  // jerk_max = 10000
  ASSERT_EQ(nv::save(app::params::kRegion, rec, sizeof rec), nv::Status::ok);
  const auto b = reboot();
  ASSERT_EQ(b.size(), 3U);
  EXPECT_EQ(b[0], "params: saved accel_max = 0 outside [0.1, 524287.0] rad/s^2; default kept");
  EXPECT_EQ(b[1], "params: saved parameter id 99 is unknown to this firmware; ignored");
  EXPECT_EQ(b[2], "params: 1 saved parameters loaded (flash copy 0, seq 1)");
  EXPECT_EQ(value("jerk_max"), 10000);
  EXPECT_EQ(value("accel_max"), 10000);
}

// The store itself, as issue 17's uploaded tables will use it: a multi-page record written in
// pieces, the size limit, and a power cut half-way leaving the previous record.
TEST(RecordStore, StagedMultiPageRecordAndPowerCut) {
  host::nv_reset(6U);  // pages 0-1 params, 2-5 a two-page region
  const nv::Region r{nv::Kind::gain_tables, 2U, 2U};
  std::vector<std::uint8_t> a(3001), b(3001);
  for (std::size_t k = 0; k < a.size(); ++k) a[k] = static_cast<std::uint8_t>(k * 7U), b[k] = static_cast<std::uint8_t>(k * 13U + 1U);
  auto write = [&](const std::vector<std::uint8_t>& d) {
    nv::Writer w;
    nv::Status st = nv::begin(w, r);
    for (std::size_t off = 0; st == nv::Status::ok && off < d.size(); off += 61U)
      st = nv::append(w, d.data() + off, std::min<std::size_t>(61U, d.size() - off));
    return st == nv::Status::ok ? nv::commit(w) : st;
  };
  ASSERT_EQ(write(a), nv::Status::ok);
  nv::Found f;
  ASSERT_EQ(nv::find(r, f), nv::Status::ok);
  EXPECT_EQ(f.length, a.size());
  std::vector<std::uint8_t> got(a.size());
  ASSERT_EQ(nv::read(r, f, 0U, got.data(), got.size()), nv::Status::ok);
  EXPECT_EQ(got, a);
  // another kind's region does not see it, and a record larger than the region is refused
  nv::Found p;
  EXPECT_EQ(nv::find(app::params::kRegion, p), nv::Status::empty);
  std::vector<std::uint8_t> big(nv::capacity(r) + 1U);
  EXPECT_EQ(nv::save(r, big.data(), big.size()), nv::Status::too_long);
  EXPECT_EQ(nv::find(r, f), nv::Status::ok) << "the refused write erased nothing";
  // power cut in the middle of writing b (after the erases and 200 double words)
  host::nv_cut_power_after(2U + 200U);
  EXPECT_EQ(write(b), nv::Status::flash_error);
  host::nv_power_on();
  ASSERT_EQ(nv::find(r, f), nv::Status::ok);
  EXPECT_EQ(f.seq, 1U);
  ASSERT_EQ(nv::read(r, f, 0U, got.data(), got.size()), nv::Status::ok);
  EXPECT_EQ(got, a);
  ASSERT_EQ(write(b), nv::Status::ok);
  ASSERT_EQ(nv::find(r, f), nv::Status::ok);
  EXPECT_EQ(f.seq, 2U);
  ASSERT_EQ(nv::read(r, f, 0U, got.data(), got.size()), nv::Status::ok);
  EXPECT_EQ(got, b);
  // a region beyond the reserved pages
  EXPECT_EQ(nv::find(nv::Region{nv::Kind::gain_tables, 4U, 2U}, f), nv::Status::bad_region);
  host::nv_reset();
}

// The host back end keeps the MCU's rules: double-word units, no program over programmed words.
TEST(RecordStore, HostFlashRefusesWhatTheMcuRefuses) {
  host::nv_reset();
  const std::uint8_t d[16] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
  EXPECT_FALSE(hinf::hal::nv_program(0U, 4U, d, 8U)) << "misaligned";
  EXPECT_FALSE(hinf::hal::nv_program(0U, 0U, d, 12U)) << "not whole double words";
  EXPECT_TRUE(hinf::hal::nv_program(0U, 0U, d, 16U));
  EXPECT_FALSE(hinf::hal::nv_program(0U, 8U, d, 8U)) << "over a programmed double word";
  EXPECT_FALSE(hinf::hal::nv_erase(2U)) << "beyond the reserved pages";
  EXPECT_TRUE(hinf::hal::nv_erase(0U));
  EXPECT_TRUE(hinf::hal::nv_program(0U, 8U, d, 8U));
  host::nv_reset();
}

}  // namespace

namespace {

// `info`: what is on the board, one fact per line; `help`: every command group.
TEST_F(Params, InfoNamesTheBuildTheBoardAndTheTablesAndHelpListsTheCommands) {
  const auto info = cmd("info");
  ASSERT_GE(info.size(), 6U);
  EXPECT_EQ(info[0].rfind(std::string("info firmware hinf-fw ") + hinf::build::kVersion + " git " + hinf::build::kGitHash +
                              " built " + hinf::build::kBuildDate + " protocol 1",
                          0),
            0U)
      << info[0];
  EXPECT_EQ(info[1].rfind(std::string("info board ") + hinf::board::kName, 0), 0U) << info[1];
  EXPECT_EQ(info[2], std::string("info design pi angle true motor ") + hinf::motor::kName);
  char crc[16];
  std::snprintf(crc, sizeof crc, "0x%08x", static_cast<unsigned>(hinf::drive::shipped_table(hinf::drive::ShippedTable::robust)->header.crc32));
  EXPECT_EQ(info[4].rfind(std::string("info table robust crc32 ") + crc, 0), 0U) << info[4];
  EXPECT_NE(info[4].find("boot check passed"), std::string::npos);
  EXPECT_EQ(info.back(), "ok info");
  const auto help = cmd("help");
  ASSERT_GE(help.size(), 2U);
  std::string all;
  for (const auto& l : help) all += l + "\n";
  for (const char* c : {"info", "status", "run", "design", "ref paper31", "deadtime_comp", "params", "get NAME", "set NAME VALUE",
                        "save", "keepalive", "inject"})
    EXPECT_NE(all.find(c), std::string::npos) << c;
  EXPECT_EQ(help.back(), "ok help");
}

}  // namespace
