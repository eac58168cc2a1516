# Compiler options shared by the whole tree, as interface targets.
#
# hinf_firmware_options: everything under firmware/ and hal/ (except hal/host) links it.
#   Freestanding discipline: no exceptions, no RTTI, sections per function/data (so the linker
#   drops what is unused and the map file is per function), strict warnings as errors.
add_library(hinf_firmware_options INTERFACE)
target_compile_features(hinf_firmware_options INTERFACE cxx_std_17)
target_compile_options(hinf_firmware_options INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-fno-exceptions -fno-rtti -fno-threadsafe-statics>
  -ffunction-sections -fdata-sections
  -Wall -Wextra -Werror -Wconversion -Wsign-conversion -Wdouble-promotion -Wundef -Wshadow
  -Wcast-align -Wnull-dereference
)

# hinf_host_options: host-only code (emulator, tools, tests): warnings, no freestanding limits.
add_library(hinf_host_options INTERFACE)
target_compile_features(hinf_host_options INTERFACE cxx_std_17)
target_compile_options(hinf_host_options INTERFACE -Wall -Wextra -Werror -Wno-error=deprecated-declarations)

# Sanitizers for the host-asan preset apply to every host target.
option(HINF_SANITIZE "Build host code with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
if(HINF_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Trapping overflow debug mode (preset host-trap): signed-integer overflow and invalid shifts
# trap (no runtime library needed), and the fixed-point helpers check their preconditions
# (firmware/fixed/q.h, HINF_FX_CHECK). Host only.
option(HINF_TRAP_OVERFLOW "Host: trap on signed overflow / bad shifts, HINF_FX_CHECK=1 in fixed/q.h" OFF)
if(HINF_TRAP_OVERFLOW)
  if(NOT HINF_TARGET STREQUAL "host")
    message(FATAL_ERROR "HINF_TRAP_OVERFLOW is a host debug mode")
  endif()
  add_compile_options(-fsanitize=signed-integer-overflow,shift -fsanitize-undefined-trap-on-error)
  add_compile_definitions(HINF_FX_CHECK=1)
endif()

# CPU selections for the cross build (the toolchain file sets none, so one configure can build
# the Cortex-M4 firmware and the Cortex-M0+ no-float check side by side).
if(HINF_TARGET STREQUAL "cm4")
  add_library(hinf_cpu_cm4 INTERFACE)
  target_compile_options(hinf_cpu_cm4 INTERFACE -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16)
  target_link_options(hinf_cpu_cm4 INTERFACE -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16)
  add_library(hinf_cpu_cm0plus INTERFACE)
  target_compile_options(hinf_cpu_cm0plus INTERFACE -mcpu=cortex-m0plus -mthumb -mfloat-abi=soft)
  target_link_options(hinf_cpu_cm0plus INTERFACE -mcpu=cortex-m0plus -mthumb -mfloat-abi=soft)
endif()
