// Two-copy record store on the reserved flash pages (record_store.h). MAIN LOOP only.
#include "app/record_store.h"

#include "hal/hal.h"
#include "hal/nv.h"
#include "util/crc32.h"

namespace hinf::app::nv {
namespace {

namespace hal = hinf::hal;

std::uint32_t get_u32(const std::uint8_t* p) {
  return std::uint32_t{p[0]} | std::uint32_t{p[1]} << 8U | std::uint32_t{p[2]} << 16U | std::uint32_t{p[3]} << 24U;
}
void put_u32(std::uint8_t* p, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) p[k] = static_cast<std::uint8_t>(v >> (8 * k));
}

bool region_ok(const Region& r) {
  return r.pages != 0U && std::uint32_t{r.first_page} + 2U * r.pages <= hal::nv_page_count();
}
std::uint32_t first_page(const Region& r, std::uint8_t copy) { return std::uint32_t{r.first_page} + copy * std::uint32_t{r.pages}; }

// Payload byte `offset` of a copy as (page, offset in page).
bool read_payload(const Region& r, std::uint8_t copy, std::uint32_t offset, std::uint8_t* dst, std::size_t n) {
  constexpr auto kPage = static_cast<std::uint32_t>(hal::kNvPageBytes);
  std::uint32_t pos = static_cast<std::uint32_t>(kHeaderBytes) + offset;
  while (n > 0U) {
    const std::uint32_t page = pos / kPage, in = pos % kPage;
    const std::size_t take = n < hal::kNvPageBytes - in ? n : hal::kNvPageBytes - in;
    if (!hal::nv_read(first_page(r, copy) + page, in, dst, take)) return false;
    dst += take, n -= take, pos += static_cast<std::uint32_t>(take);
  }
  return true;
}

bool program_payload(const Region& r, std::uint8_t copy, std::uint32_t offset, const std::uint8_t* src, std::size_t n) {
  const std::uint32_t pos = static_cast<std::uint32_t>(kHeaderBytes) + offset;  // n = one double word, never across a page
  constexpr auto kPage = static_cast<std::uint32_t>(hal::kNvPageBytes);
  return hal::nv_program(first_page(r, copy) + pos / kPage, pos % kPage, src, n);
}

// CRC-32 of `length` payload bytes of a copy, read back in small pieces (no large buffer).
bool payload_crc(const Region& r, std::uint8_t copy, std::uint32_t length, std::uint32_t& crc) {
  std::uint32_t c = util::kCrc32Init;
  std::uint8_t buf[32];
  for (std::uint32_t off = 0U; off < length;) {
    const std::size_t n = length - off < sizeof buf ? length - off : sizeof buf;
    if (!read_payload(r, copy, off, buf, n)) return false;
    for (std::size_t k = 0U; k < n; ++k) c = util::crc32_update(c, buf[k]);
    off += static_cast<std::uint32_t>(n);
  }
  crc = util::crc32_final(c);
  return true;
}

struct Header {
  std::uint32_t length = 0U, seq = 0U, crc = 0U;
};

CopyState inspect(const Region& r, std::uint8_t copy, Header& h) {
  std::uint8_t b[kHeaderBytes];
  if (!hal::nv_read(first_page(r, copy), 0U, b, sizeof b)) return CopyState::bad_header;
  bool erased = true;
  for (std::uint8_t x : b) erased = erased && x == 0xFFU;
  if (erased) {
    std::uint8_t first[hal::kNvWriteBytes];
    if (!read_payload(r, copy, 0U, first, sizeof first)) return CopyState::bad_header;
    for (std::uint8_t x : first) {
      if (x != 0xFFU) return CopyState::incomplete;
    }
    return CopyState::erased;
  }
  if (get_u32(b) != kMagic || util::crc32(b, 20U) != get_u32(b + 20)) return CopyState::bad_header;
  if ((b[4] | b[5] << 8U) != static_cast<int>(r.kind)) return CopyState::wrong_kind;
  if ((b[6] | b[7] << 8U) != kHeaderVersion) return CopyState::bad_header;
  h.length = get_u32(b + 8);
  h.seq = get_u32(b + 12);
  h.crc = get_u32(b + 16);
  if (h.length > capacity(r)) return CopyState::bad_header;
  std::uint32_t c = 0U;
  if (!payload_crc(r, copy, h.length, c) || c != h.crc) return CopyState::bad_crc;
  return CopyState::valid;
}

// Serial-number order of sequence numbers: a is newer than b.
bool newer(std::uint32_t a, std::uint32_t b) { return static_cast<std::int32_t>(a - b) > 0; }

}  // namespace

const char* status_text(Status s) {
  switch (s) {
    case Status::ok: return "ok";
    case Status::empty: return "no valid copy";
    case Status::bad_region: return "region outside the reserved flash pages";
    case Status::too_long: return "record larger than its region";
    case Status::flash_error: return "flash erase/program failed";
    case Status::not_open: return "no write in progress";
  }
  return "unknown";
}

const char* copy_state_text(CopyState s) {
  switch (s) {
    case CopyState::valid: return "valid";
    case CopyState::erased: return "erased";
    case CopyState::incomplete: return "interrupted write";
    case CopyState::bad_header: return "bad header";
    case CopyState::bad_crc: return "payload CRC mismatch";
    case CopyState::wrong_kind: return "another record kind";
  }
  return "unknown";
}

Status find(const Region& r, Found& f) {
  f = Found{};
  if (!region_ok(r)) return Status::bad_region;
  Header h[2];
  f.state[0] = inspect(r, 0U, h[0]);
  f.state[1] = inspect(r, 1U, h[1]);
  const bool v0 = f.state[0] == CopyState::valid, v1 = f.state[1] == CopyState::valid;
  if (!v0 && !v1) return Status::empty;
  f.copy = (v1 && (!v0 || newer(h[1].seq, h[0].seq))) ? 1U : 0U;
  f.seq = h[f.copy].seq;
  f.length = h[f.copy].length;
  return Status::ok;
}

Status read(const Region& r, const Found& f, std::uint32_t offset, std::uint8_t* dst, std::size_t n) {
  if (!region_ok(r)) return Status::bad_region;
  if (offset > f.length || n > f.length - offset) return Status::too_long;
  return read_payload(r, f.copy, offset, dst, n) ? Status::ok : Status::flash_error;
}

Status begin(Writer& w, const Region& r) {
  w = Writer{};
  Found f;
  const Status st = find(r, f);
  if (st == Status::bad_region) return st;
  w.region = r;
  w.copy = st == Status::ok ? static_cast<std::uint8_t>(1U - f.copy) : 0U;
  w.seq = st == Status::ok ? f.seq + 1U : 1U;
  for (std::uint32_t p = 0U; p < r.pages; ++p) {
    if (!hal::nv_erase(first_page(r, w.copy) + p)) return Status::flash_error;
    hal::watchdog_kick();  // a page erase takes tens of ms: a multi-page record must not starve the watchdog
  }
  w.crc = util::kCrc32Init;
  w.open = true;
  return Status::ok;
}

Status append(Writer& w, const std::uint8_t* src, std::size_t n) {
  if (!w.open) return Status::not_open;
  if (n > capacity(w.region) - w.length) {
    w.open = false;
    return Status::too_long;
  }
  for (std::size_t k = 0U; k < n; ++k) {
    w.crc = util::crc32_update(w.crc, src[k]);
    w.pending[w.fill++] = src[k];
    if (w.fill == sizeof w.pending) {
      if (!program_payload(w.region, w.copy, static_cast<std::uint32_t>(w.length + k + 1U - sizeof w.pending), w.pending,
                           sizeof w.pending)) {
        w.open = false;
        return Status::flash_error;
      }
      w.fill = 0U;
    }
  }
  w.length += static_cast<std::uint32_t>(n);
  return Status::ok;
}

Status commit(Writer& w) {
  if (!w.open) return Status::not_open;
  w.open = false;
  if (w.fill != 0U) {
    for (std::size_t k = w.fill; k < sizeof w.pending; ++k) w.pending[k] = 0xFFU;
    if (!program_payload(w.region, w.copy, w.length - w.fill, w.pending, sizeof w.pending)) return Status::flash_error;
  }
  const std::uint32_t crc = util::crc32_final(w.crc);
  std::uint32_t back = 0U;
  if (!payload_crc(w.region, w.copy, w.length, back) || back != crc) return Status::flash_error;
  std::uint8_t h[kHeaderBytes];
  put_u32(h, kMagic);
  h[4] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(w.region.kind));
  h[5] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(w.region.kind) >> 8U);
  h[6] = static_cast<std::uint8_t>(kHeaderVersion);
  h[7] = static_cast<std::uint8_t>(kHeaderVersion >> 8U);
  put_u32(h + 8, w.length);
  put_u32(h + 12, w.seq);
  put_u32(h + 16, crc);
  put_u32(h + 20, util::crc32(h, 20U));
  if (!hal::nv_program(first_page(w.region, w.copy), 0U, h, sizeof h)) return Status::flash_error;
  Found f;
  return find(w.region, f) == Status::ok && f.copy == w.copy && f.seq == w.seq ? Status::ok : Status::flash_error;
}

Status save(const Region& r, const std::uint8_t* src, std::size_t n) {
  if (n > capacity(r)) return Status::too_long;
  Writer w;
  Status st = begin(w, r);
  if (st == Status::ok) st = append(w, src, n);
  if (st == Status::ok) st = commit(w);
  return st;
}

}  // namespace hinf::app::nv
