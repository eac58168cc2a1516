// Host back end of the NV storage contract (hal/nv.h): the reserved flash pages as a RAM image
// with the STM32G4's programming rules, optionally mirrored to a file (the emulator's "flash
// page"), and an injectable power cut for tests. Host code (standard library allowed).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace hinf::hal::host {

// Default number of reserved pages: as the STM32G431 image (hal/stm32g4/stm32g431xb.ld).
inline constexpr std::uint32_t kNvDefaultPages = 2U;

// Power-on state: `pages` erased pages, no file, no power cut armed.
void nv_reset(std::uint32_t pages = kNvDefaultPages);
// Backs the image with a file: loads it if it exists (its size must be pages * page size), else
// creates it erased; every erase/program is written through. false with a message on an error.
bool nv_attach_file(const std::string& path, std::string& error);
// Power cut: after `ops` more erase/program operations (one program call of n double words counts
// n operations) the power fails: the interrupted operation leaves its page / double word
// undefined, every later one does nothing and reports failure, until nv_power_on().
void nv_cut_power_after(std::uint64_t ops);
void nv_power_on();
bool nv_power_failed();
// Operations (erases + double words programmed) since nv_reset.
std::uint64_t nv_ops();
// The raw image (tests corrupt it directly); page p starts at p * kNvPageBytes.
std::vector<std::uint8_t>& nv_image();

}  // namespace hinf::hal::host
