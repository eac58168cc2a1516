// The HAL contract for non-volatile storage: the flash pages reserved for the firmware's own
// records (saved parameters; later the uploaded gain tables), outside the code image.
//
// Same facade as hal/hal.h: declared here, defined by exactly one back end (hal/stm32g4: the
// STM32G431's own flash, pages at the top of the device reserved by the linker script; hal/host:
// a RAM image, optionally a file, with an injectable power cut). MAIN LOOP ONLY, never in
// interrupt context: an erase stalls every flash read of the core for the page-erase time
// (tens of ms, the device datasheet's tERASE), so the firmware writes only while the drive is idle (gates off).
//
// The unit of programming is the STM32G4's double word; every back end enforces the MCU's rules,
// so code that works on the host works on the board:
//  * erase sets every byte of a page to 0xFF;
//  * program writes whole double words (offset and length multiples of kNvWriteBytes) over
//    erased double words only; writing a double word twice without an erase fails;
//  * a power loss during an erase or a program leaves that page / double word undefined (the
//    host's power cut fills it with a pattern that is neither erased nor what was written).
// Page numbers are relative to the reserved area (0 .. nv_page_count() - 1).
#pragma once

#include <cstddef>
#include <cstdint>

namespace hinf::hal {

inline constexpr std::size_t kNvPageBytes = 2048U;  // STM32G431 flash page: 128 KiB in 64 pages
inline constexpr std::size_t kNvWriteBytes = 8U;    // one double word, the G4's programming unit

// Pages reserved for records (hal/stm32g4/stm32g431xb.ld: the NV region; host: configurable).
std::uint32_t nv_page_count();
// Erases one page (all bytes 0xFF). false: page out of range or the flash reported an error.
bool nv_erase(std::uint32_t page);
// Programs len bytes at offset of page. false: misaligned, out of range, not erased, or an error.
bool nv_program(std::uint32_t page, std::uint32_t offset, const std::uint8_t* src, std::size_t len);
// Copies len bytes from offset of page. false: out of range.
bool nv_read(std::uint32_t page, std::uint32_t offset, std::uint8_t* dst, std::size_t len);

}  // namespace hinf::hal
