# tools/hinf_gains: offline gain-table generator (C++17, Eigen; design and motor files through
# tools/config).
# Built as part of the host tree, or standalone with the host compiler (the cm4 cross build
# builds it this way through ExternalProject_Add, see firmware/CMakeLists.txt):
#   cmake -S tools/hinf_gains -B build/hinf_gains_host && cmake --build build/hinf_gains_host
cmake_minimum_required(VERSION 3.25)
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  project(hinf_gains LANGUAGES CXX)
  set(CMAKE_CXX_STANDARD 17)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  set(CMAKE_CXX_EXTENSIONS OFF)
  if(NOT CMAKE_BUILD_TYPE)
    set(CMAKE_BUILD_TYPE Release)
  endif()
  add_library(hinf_host_options INTERFACE)
  target_compile_options(hinf_host_options INTERFACE -Wall -Wextra)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
if(NOT TARGET hinf_config_lib)  # standalone: the config library is built here too
  add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../config ${CMAKE_CURRENT_BINARY_DIR}/config EXCLUDE_FROM_ALL)
endif()

set(_fw ${CMAKE_CURRENT_SOURCE_DIR}/../../firmware)
# The design-file loader alone: what the config tests need of this tool, and all a tree builds of
# it when it is given a prebuilt tool (HINF_GAIN_TOOL, as the sanitizer preset of the test command
# is: the Eigen solvers are then tested once, in the tree that builds them).
add_library(hinf_gains_design STATIC
  src/design.cpp
  # The firmware's own table format and CRC, so the tool serialises exactly what firmware checks.
  ${_fw}/control/gain_table.cpp
  ${_fw}/util/crc32.cpp
)
target_include_directories(hinf_gains_design PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src ${_fw})
target_link_libraries(hinf_gains_design PUBLIC Eigen3::Eigen hinf_config_lib hinf_host_options)
# Eigen's MatrixFunctions trigger a few deprecated-copy warnings in GCC 12.
target_compile_options(hinf_gains_design PUBLIC -Wno-deprecated-copy)
# Line tables only (-g1: backtraces, sanitizer reports and stepping by line keep working) where the
# build asks for debug information: full -g on the Eigen-heavy sources is about a quarter of their
# compile time (src/paper.cpp at -O2: 38.5 s CPU with -g, 27.9 s with -g1).
target_compile_options(hinf_gains_design PUBLIC $<$<CONFIG:RelWithDebInfo,Debug>:-g1>)
if(HINF_GAIN_TOOL AND NOT CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  return()
endif()

add_library(hinf_gains_lib STATIC
  src/riccati.cpp
  src/paper.cpp
  src/dre.cpp
  src/robust.cpp
  src/table.cpp
  src/run.cpp
  src/refine.cpp
  src/image.cpp
)
target_link_libraries(hinf_gains_lib PUBLIC hinf_gains_design)

add_executable(hinf_gains src/main.cpp)
target_link_libraries(hinf_gains PRIVATE hinf_gains_lib)
# the board the motor is checked at without --board (the firmware build passes its HINF_BOARD)
target_compile_definitions(hinf_gains PRIVATE
  HINF_GAINS_DEFAULT_BOARD="${CMAKE_CURRENT_SOURCE_DIR}/../../config/boards/nucleo_g431rb_ihm07m1.toml")
include(GNUInstallDirs)
install(TARGETS hinf_gains RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

find_package(benchmark QUIET)
if(benchmark_FOUND AND NOT CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  add_executable(hinf_gains_bench bench/hinf_gains_bench.cpp)
  target_link_libraries(hinf_gains_bench PRIVATE hinf_gains_lib benchmark::benchmark)
  target_compile_definitions(hinf_gains_bench PRIVATE
    HINF_DESIGNS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../config/designs")
endif()
