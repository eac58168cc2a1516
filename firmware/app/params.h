// Named run-time parameters in SI units: one table (name, unit, range, default, resolution, the
// conversion to the firmware's fixed-point setting), read and written by both front ends (console
// `get`/`set`/`params`/`save`, framed param_info/param_set/param_save), saved to flash as one
// record of the record store (record_store.h) and loaded at boot. MAIN LOOP only.
//
// A parameter's value is an integer count of 10^-decimals of its unit (accel_max 1000.0 rad/s^2 is
// 10000 with decimals 1), so no floating point crosses the table. The setting it stands for is
// the firmware's own (Config, App, the protections): `get` converts that setting back, so the
// value shown is the one in force (telemetry_rate: the rate of the whole decimation applied).
#pragma once

#include <cstddef>
#include <cstdint>

#include "app/app_state.h"
#include "app/record_store.h"

namespace hinf::app::params {

enum Flags : std::uint8_t {
  kReadOnly = 1U,  // fixed by the build (board file); listed, never set
  kOnOff = 2U,     // 0 = off, 1 = on (console: on|off)
  kIdleOnly = 4U,  // set only while the drive is idle or in fault (the ISR reads it)
};

struct Def {
  std::uint16_t id;        // stable id of the saved record (never reused)
  const char* name;
  const char* unit;
  std::uint8_t decimals;   // value = count / 10^decimals unit
  std::uint8_t flags;
  std::int32_t min, max, def;  // counts
  const char* what;        // one line for `params`
};

std::size_t count();
const Def& def(std::size_t k);
// Index of a name, or -1.
int find(const char* name);
// The value in force.
std::int32_t get(const App& a, std::size_t k);

enum class SetStatus : std::uint8_t { ok = 0U, out_of_range, read_only, busy };
// Range check, state check (kIdleOnly), then the conversion into the firmware's setting.
SetStatus set(App& a, std::size_t k, std::int32_t v);

// The flash record of the parameters (two copies at the first reserved pages).
inline constexpr nv::Region kRegion{nv::Kind::params, 0U, 1U};
// Saves every settable parameter; only while the drive is idle (flash writes stall the core).
nv::Status save(const App& a, nv::Found& written);
// Boot (init, before the boot command batch): the saved values if the record is valid, else the
// defaults; one console line says which (and each saved value that was not taken).
void load_at_boot(App& a);

// Console commands `params`, `get`, `set`, `save`; true if tok[0] was one (reply sent).
bool command(App& a, char* const* tok, int nt);

}  // namespace hinf::app::params
