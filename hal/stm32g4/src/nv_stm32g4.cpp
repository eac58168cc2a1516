// STM32G431 back end of the NV storage contract (hal/nv.h): the pages of the linker script's NV
// region (stm32g431xb.ld: the top 4 KiB of the 128 KiB flash, outside the image), erased and
// programmed through the FLASH interface's registers (registers.h). MAIN LOOP only.
//
// While an erase or program runs, every flash read of the core waits (single bank): the main
// loop waits here anyway, and the PWM interrupt (its code in CCM, but its vector and the tables
// in flash) is delayed, not lost; the firmware writes only while the drive is idle (gates off).
#include <cstring>

#include "hal/nv.h"
#include "hal_stm32g4/registers.h"

extern "C" {
extern const std::uint8_t __nv_start[], __nv_end[];  // stm32g431xb.ld
}

namespace hinf::hal {
namespace {

using namespace stm32;

std::uintptr_t nv_base() { return reinterpret_cast<std::uintptr_t>(__nv_start); }

void wait_idle() {
  while ((FLASH().SR & flash::SR_BSY) != 0U) {
  }
}

bool unlock() {
  wait_idle();
  if ((FLASH().CR & flash::CR_LOCK) != 0U) {
    FLASH().KEYR = flash::KEY1;
    FLASH().KEYR = flash::KEY2;
  }
  FLASH().SR = flash::SR_ERRORS | flash::SR_EOP;  // write 1 to clear what an earlier operation left
  return (FLASH().CR & flash::CR_LOCK) == 0U;
}

void lock() { FLASH().CR = flash::CR_LOCK; }

// The data cache may hold words of the page just erased or programmed: reset it.
void flush_data_cache() {
  FLASH().ACR = FLASH().ACR & ~flash::ACR_DCEN;
  FLASH().ACR = FLASH().ACR | flash::ACR_DCRST;
  FLASH().ACR = FLASH().ACR & ~flash::ACR_DCRST;
  FLASH().ACR = FLASH().ACR | flash::ACR_DCEN;
}

bool finish() {
  wait_idle();
  const bool ok = (FLASH().SR & flash::SR_ERRORS) == 0U;
  FLASH().SR = flash::SR_ERRORS | flash::SR_EOP;
  lock();
  flush_data_cache();
  return ok;
}

}  // namespace

std::uint32_t nv_page_count() {
  return static_cast<std::uint32_t>((reinterpret_cast<std::uintptr_t>(__nv_end) - nv_base()) / kNvPageBytes);
}

bool nv_erase(std::uint32_t page) {
  if (page >= nv_page_count() || !unlock()) return false;
  const std::uint32_t pnb = static_cast<std::uint32_t>((nv_base() - kFlashBase) / flash::kPageBytes) + page;
  FLASH().CR = flash::CR_PER | ((pnb << flash::CR_PNB_Pos) & flash::CR_PNB_Msk);
  FLASH().CR = FLASH().CR | flash::CR_STRT;
  return finish();
}

bool nv_program(std::uint32_t page, std::uint32_t offset, const std::uint8_t* src, std::size_t len) {
  if (page >= nv_page_count() || offset % kNvWriteBytes != 0U || len % kNvWriteBytes != 0U || offset > kNvPageBytes ||
      len > kNvPageBytes - offset || !unlock())
    return false;
  FLASH().CR = flash::CR_PG;
  auto* dst = reinterpret_cast<volatile std::uint32_t*>(nv_base() + std::uintptr_t{page} * kNvPageBytes + offset);
  bool ok = true;
  for (std::size_t k = 0; k < len && ok; k += kNvWriteBytes) {
    std::uint32_t w[2];
    std::memcpy(w, src + k, sizeof w);
    dst[k / 4U] = w[0];  // the two words of one double word, in order (the second starts the programming)
    dst[k / 4U + 1U] = w[1];
    wait_idle();
    ok = (FLASH().SR & flash::SR_ERRORS) == 0U;
  }
  FLASH().CR = 0U;
  return finish() && ok;
}

bool nv_read(std::uint32_t page, std::uint32_t offset, std::uint8_t* dst, std::size_t len) {
  if (page >= nv_page_count() || offset > kNvPageBytes || len > kNvPageBytes - offset) return false;
  std::memcpy(dst, reinterpret_cast<const std::uint8_t*>(nv_base() + std::uintptr_t{page} * kNvPageBytes + offset), len);
  return true;
}

}  // namespace hinf::hal
