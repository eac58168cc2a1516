# hinf-drive: one tree, two kinds of build.
#   HINF_TARGET=host : everything that runs on the PC (firmware compiled natively, HAL host back
#                      end, emulator, offline tools, tests).
#   HINF_TARGET=cm4  : the firmware cross-compiled for Cortex-M4 (cmake/arm-none-eabi.cmake),
#                      the QEMU test image, and the no-floating-point link check (Cortex-M0+).
# The build, not the source, chooses the back end: firmware/ has no #ifdef for the target.
cmake_minimum_required(VERSION 3.25)
project(hinf_drive VERSION 0.1.0 LANGUAGES C CXX ASM)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

set(HINF_TARGET "host" CACHE STRING "What to build: host or cm4")
set_property(CACHE HINF_TARGET PROPERTY STRINGS host cm4)
if(NOT HINF_TARGET MATCHES "^(host|cm4)$")
  message(FATAL_ERROR "HINF_TARGET='${HINF_TARGET}': expected 'host' or 'cm4'")
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(HinfOptions)
include(HinfPython)

enable_testing()

# Every layer is added explicitly (a missing one is a configure error, never skipped); a layer
# never reaches into another's folder.
add_subdirectory(firmware)
add_subdirectory(hal)
if(HINF_TARGET STREQUAL "host")
  add_subdirectory(host_sim)
  add_subdirectory(tools)
  add_subdirectory(tests)
else()
  add_subdirectory(tests/target)
endif()
