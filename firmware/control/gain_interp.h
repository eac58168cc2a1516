// Run-time interpolation of a gain table (control/gain_table.h) at the scheduling point, into a
// double buffer that the ISR reads without locks.
//
// Interpolation (MAIN LOOP): given the scheduling value x in GRID UNITS (x = value * 2^grid_shift,
// the table's own fixed format; the caller converts i* or omega* with a compile-time Coef), find
// the grid interval [g_k, g_k+1] containing x by binary search and interpolate every entry's
// mantissa linearly:  out_e = m_k,e + round((m_k+1,e - m_k,e) * t),  t = (x - g_k) / (g_k+1 - g_k)
// in Q1.31 (one integer division per call, main loop only). The output keeps the table's
// per-entry shifts (value_e = out_e * 2^-entry_shift[e]), so the ISR applies them as with the
// table. Outside the grid the end point is held (clamped). Exact at grid points; otherwise within
// 1 LSB of the mantissa of the double-precision interpolation of the same table.
//
// Double buffer (GainBuffer): two arrays; `ready` is the index of the latest COMPLETE one.
//   main loop: p = begin_write() -> the array NOT published; fill it; publish() stores the new
//              index with release ordering (all writes to the array happen before it).
//   ISR:       q = latest() (acquire load) once per period; use q only within that ISR call.
// Why this is safe on a single-core Cortex-M with the ISR preempting the main loop: the ISR runs
// to completion before the main loop resumes, so (1) the ISR never observes the array being
// written (it is never the published one), and (2) when the main loop starts writing the other
// array after a publish, no ISR invocation can be in the middle of reading it: an ISR that read
// the old index has already returned. The index is a single byte (atomic load/store, no
// read-modify-write: nothing needs LDREX/STREX, so it also holds on a Cortex-M0+). No lock, no
// blocking, no retry loop in the ISR. (Two cores or a reader that keeps the pointer across calls
// would need a third buffer or a sequence counter: not the case here.)
#pragma once

#include <atomic>
#include <cstdint>

#include "control/gain_table.h"
#include "fixed/q.h"

namespace hinf::ctl {

// Interpolates every entry of `table` at x_grid (grid units) into out[0 .. entry_count-1] and
// returns the width of the grid interval used (grid units, exact; outside the grid, the end
// interval's): the table's resolution there (the scheduling step of drive/laws.h).
// Precondition: verify_gain_table(table, ...) == kOk (strictly increasing grid, sizes in range).
// Rounds to nearest (ties up); the interpolated mantissa lies between its two grid values, so it
// cannot overflow. MAIN LOOP ONLY (one division, a binary search over the grid).
std::uint32_t gain_interp(const GainTable& table, std::int32_t x_grid, std::int32_t* out);

// A speed in Q16 rad/s -> a table's grid units (2^-GridShift rad/s), clamped to [lo, hi] (the
// grid's ends: gain_interp holds the end point outside the grid anyway; the clamp keeps the result
// in int32). Exact for GridShift >= 16 (the int64 product of a Q16 value and 2^(GridShift-16) is
// bounded by the clamp's int32 ends), else rounds to nearest (ties up). MAIN LOOP.
template <int GridShift>
constexpr std::int32_t omega_to_grid(std::int32_t omega_Q16_radps, std::int32_t lo, std::int32_t hi) {
  std::int64_t x = omega_Q16_radps;
  if constexpr (GridShift >= 16) {
    x = x * (std::int64_t{1} << (GridShift - 16));
  } else {
    x = fx::rshift_round(x, static_cast<unsigned>(16 - GridShift));
  }
  return static_cast<std::int32_t>(x < lo ? lo : (x > hi ? hi : x));
}

// A length in a table's grid units (2^-GridShift rad/s) -> Q16 rad/s, rounded down (toward 0),
// saturating at 2^31 - 1. MAIN LOOP.
template <int GridShift>
constexpr std::int32_t grid_to_omega_Q16(std::uint32_t len) {
  static_assert(GridShift > -16, "a Q16 length of a grid unit fits int64");
  std::uint64_t v = len;
  if constexpr (GridShift >= 16) {
    v >>= static_cast<unsigned>(GridShift - 16);
  } else {
    v <<= static_cast<unsigned>(16 - GridShift);
  }
  return v > 2147483647U ? 2147483647 : static_cast<std::int32_t>(v);
}

template <std::uint16_t MaxEntries>
class GainBuffer {
 public:
  // MAIN LOOP: the array that is not published (safe to write).
  std::int32_t* begin_write() { return buf_[1U - ready_.load(std::memory_order_relaxed)]; }
  // MAIN LOOP: makes the array returned by begin_write() the latest complete one.
  void publish() { ready_.store(static_cast<std::uint8_t>(1U - ready_.load(std::memory_order_relaxed)), std::memory_order_release); }
  // CALLED IN INTERRUPT CONTEXT: the latest complete array (valid for this ISR call).
  const std::int32_t* latest() const { return buf_[ready_.load(std::memory_order_acquire)]; }
  std::uint8_t ready_index() const { return ready_.load(std::memory_order_acquire); }

 private:
  std::int32_t buf_[2][MaxEntries] = {};
  std::atomic<std::uint8_t> ready_{0U};
};

}  // namespace hinf::ctl
