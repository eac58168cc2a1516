// Host back end of the NV storage contract (hal/nv.h, hal_host/nv.h): a RAM image of the reserved
// pages with the STM32G4's rules (double-word programming over erased words only), an optional
// backing file and an injectable power cut.
#include "hal_host/nv.h"

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "hal/nv.h"

namespace hinf::hal::host {
namespace {

struct Nv {
  std::vector<std::uint8_t> image = std::vector<std::uint8_t>(kNvDefaultPages * kNvPageBytes, 0xFFU);
  std::string file;
  bool cut_armed = false;
  std::uint64_t ops_left = 0U;
  bool failed = false;
  std::uint64_t ops = 0U;
};
Nv g_nv;

std::uint32_t pages() { return static_cast<std::uint32_t>(g_nv.image.size() / kNvPageBytes); }

// Pattern of an interrupted operation: neither erased (0xFF) nor, in general, what was written.
void scramble(std::uint8_t* p, std::size_t n) {
  for (std::size_t k = 0; k < n; ++k) p[k] = static_cast<std::uint8_t>(0xA5U ^ (k * 29U));
}

void write_through(std::size_t offset, std::size_t n) {
  if (g_nv.file.empty()) return;
  if (std::FILE* f = std::fopen(g_nv.file.c_str(), "r+b")) {
    std::fseek(f, static_cast<long>(offset), SEEK_SET);
    std::fwrite(g_nv.image.data() + offset, 1, n, f);
    std::fclose(f);
  }
}

// One operation: true if it may run; false if the power is (now) off. The interrupted one is
// scrambled by the caller.
enum class Op { run, interrupted, dead };
Op next_op() {
  if (g_nv.failed) return Op::dead;
  ++g_nv.ops;
  if (g_nv.cut_armed) {
    if (g_nv.ops_left == 0U) {
      g_nv.failed = true;
      return Op::interrupted;
    }
    --g_nv.ops_left;
  }
  return Op::run;
}

}  // namespace

void nv_reset(std::uint32_t n_pages) { g_nv = Nv{}, g_nv.image.assign(std::size_t{n_pages} * kNvPageBytes, 0xFFU); }

bool nv_attach_file(const std::string& path, std::string& error) {
  if (std::FILE* f = std::fopen(path.c_str(), "rb")) {
    std::vector<std::uint8_t> img(g_nv.image.size() + 1U);
    const std::size_t n = std::fread(img.data(), 1, img.size(), f);
    std::fclose(f);
    if (n != g_nv.image.size()) {
      error = path + ": " + std::to_string(n) + " bytes, expected " + std::to_string(g_nv.image.size()) + " (" +
              std::to_string(pages()) + " pages of " + std::to_string(kNvPageBytes) + " bytes)";
      return false;
    }
    img.resize(n);
    g_nv.image = img;
  } else if (std::FILE* c = std::fopen(path.c_str(), "wb")) {
    std::fwrite(g_nv.image.data(), 1, g_nv.image.size(), c);
    std::fclose(c);
  } else {
    error = path + ": cannot create: " + std::strerror(errno);
    return false;
  }
  g_nv.file = path;
  return true;
}

void nv_cut_power_after(std::uint64_t ops) { g_nv.cut_armed = true, g_nv.ops_left = ops, g_nv.failed = false; }
void nv_power_on() { g_nv.cut_armed = false, g_nv.failed = false; }
bool nv_power_failed() { return g_nv.failed; }
std::uint64_t nv_ops() { return g_nv.ops; }
std::vector<std::uint8_t>& nv_image() { return g_nv.image; }

}  // namespace hinf::hal::host

namespace hinf::hal {

std::uint32_t nv_page_count() { return host::pages(); }

bool nv_erase(std::uint32_t page) {
  if (page >= host::pages()) return false;
  std::uint8_t* p = host::g_nv.image.data() + std::size_t{page} * kNvPageBytes;
  const host::Op op = host::next_op();
  if (op == host::Op::dead) return false;
  if (op == host::Op::interrupted) {
    host::scramble(p, kNvPageBytes / 2U);  // half erased, half garbage
    std::memset(p + kNvPageBytes / 2U, 0xFF, kNvPageBytes / 2U);
  } else {
    std::memset(p, 0xFF, kNvPageBytes);
  }
  host::write_through(std::size_t{page} * kNvPageBytes, kNvPageBytes);
  return op == host::Op::run;
}

bool nv_program(std::uint32_t page, std::uint32_t offset, const std::uint8_t* src, std::size_t len) {
  if (page >= host::pages() || offset % kNvWriteBytes != 0U || len % kNvWriteBytes != 0U || offset > kNvPageBytes ||
      len > kNvPageBytes - offset)
    return false;
  std::uint8_t* p = host::g_nv.image.data() + std::size_t{page} * kNvPageBytes + offset;
  for (std::size_t k = 0; k < len; k += kNvWriteBytes) {
    for (std::size_t b = 0; b < kNvWriteBytes; ++b) {
      if (p[k + b] != 0xFFU) return false;  // the MCU refuses to program a non-erased double word (PROGERR)
    }
    const host::Op op = host::next_op();
    if (op == host::Op::dead) return false;
    if (op == host::Op::interrupted) {
      host::scramble(p + k, kNvWriteBytes);
      host::write_through(std::size_t{page} * kNvPageBytes + offset + k, kNvWriteBytes);
      return false;
    }
    std::memcpy(p + k, src + k, kNvWriteBytes);
    host::write_through(std::size_t{page} * kNvPageBytes + offset + k, kNvWriteBytes);
  }
  return true;
}

bool nv_read(std::uint32_t page, std::uint32_t offset, std::uint8_t* dst, std::size_t len) {
  if (page >= host::pages() || offset > kNvPageBytes || len > kNvPageBytes - offset) return false;
  std::memcpy(dst, host::g_nv.image.data() + std::size_t{page} * kNvPageBytes + offset, len);
  return true;
}

}  // namespace hinf::hal
