// The firmware's one non-volatile storage mechanism: records of a kind, each kept in two copies
// on the reserved flash pages (hal/nv.h), with a sequence number and CRC-32s, so that a power
// loss at any instant of a write leaves the previous record readable. MAIN LOOP only (flash
// writes stall the core: callers write only while the drive is idle).
//
// A region is the record kind's place: copy c (0 or 1) occupies `pages` pages from
// first_page + c * pages. A copy is
//   offset 0   header, 24 bytes: u32 magic "HNVR", u16 kind, u16 header version (1), u32 payload
//              length, u32 sequence number, u32 payload CRC-32, u32 CRC-32 of the 20 bytes before
//   offset 24  payload (padded with 0xFF to whole double words)
// all little-endian, CRC-32 of util/crc32.h. A copy is valid when both CRCs match, the kind is the
// region's and the length fits; the valid copy with the higher sequence number (serial-number
// order) is the record. A write goes to the OTHER copy: erase, payload, read-back check of the
// payload CRC, header last; until the header's last double word is in place the other copy is
// still the newest valid one.
//
// Staged writes (begin / append / commit) let a large record (issue 17's uploaded gain tables)
// arrive in pieces without a RAM copy; save() is the one-call form for a small record.
#pragma once

#include <cstddef>
#include <cstdint>

#include "hal/nv.h"

namespace hinf::app::nv {

enum class Kind : std::uint16_t { params = 1U, gain_tables = 2U };

struct Region {
  Kind kind;
  std::uint16_t first_page;  // of copy 0, in the reserved area (hal::nv_page_count())
  std::uint16_t pages;       // per copy
};

inline constexpr std::size_t kHeaderBytes = 24U;
inline constexpr std::uint32_t kMagic = 0x52564E48U;  // "HNVR" little-endian
inline constexpr std::uint16_t kHeaderVersion = 1U;

enum class Status : std::uint8_t {
  ok = 0U,
  empty,         // no valid copy (erased, absent or corrupt)
  bad_region,    // the region is outside the reserved pages
  too_long,      // the payload does not fit one copy
  flash_error,   // an erase or program failed (or the read-back did not match)
  not_open,      // append/commit without a successful begin
};
const char* status_text(Status s);

// What one copy holds.
// incomplete: no header but payload bytes (a write stopped before its header).
enum class CopyState : std::uint8_t { valid = 0U, erased, incomplete, bad_header, bad_crc, wrong_kind };
const char* copy_state_text(CopyState s);

struct Found {
  std::uint8_t copy = 0U;     // the newest valid copy
  std::uint32_t seq = 0U;
  std::uint32_t length = 0U;  // payload bytes
  CopyState state[2] = {CopyState::erased, CopyState::erased};  // each copy, for messages
};

// Largest payload of a region.
constexpr std::size_t capacity(const Region& r) {
  return std::size_t{r.pages} * hal::kNvPageBytes - kHeaderBytes;
}

// The newest valid copy (ok), or empty (f.state says why for each copy).
Status find(const Region& r, Found& f);
// Copies n payload bytes from offset of the copy find() returned.
Status read(const Region& r, const Found& f, std::uint32_t offset, std::uint8_t* dst, std::size_t n);

// A staged write in progress (caller-owned; no heap).
struct Writer {
  Region region{Kind::params, 0U, 0U};
  std::uint8_t copy = 0U;
  std::uint32_t seq = 0U;
  std::uint32_t length = 0U;  // payload bytes appended
  std::uint32_t crc = 0U;     // running CRC-32 of the payload
  std::uint8_t pending[8] = {};
  std::uint8_t fill = 0U;     // bytes in pending
  bool open = false;
};
// Erases the copy that is not the newest valid one; the record stays what it was.
Status begin(Writer& w, const Region& r);
Status append(Writer& w, const std::uint8_t* src, std::size_t n);
// Pads, checks the payload read back against its CRC, writes the header: the new record.
Status commit(Writer& w);
// begin + append + commit.
Status save(const Region& r, const std::uint8_t* src, std::size_t n);

}  // namespace hinf::app::nv
