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
add_library(hinf_gains_lib STATIC
  src/design.cpp
  src/riccati.cpp
  src/paper.cpp
  src/dre.cpp
  src/robust.cpp
  src/table.cpp
  src/run.cpp
  src/refine.cpp
  # The firmware's own table format and CRC, so the tool serialises exactly what firmware checks.
  ${_fw}/control/gain_table.cpp
  ${_fw}/util/crc32.cpp
)
target_include_directories(hinf_gains_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src ${_fw})
target_link_libraries(hinf_gains_lib PUBLIC Eigen3::Eigen hinf_config_lib hinf_host_options)
# Eigen's MatrixFunctions trigger a few deprecated-copy warnings in GCC 12.
target_compile_options(hinf_gains_lib PUBLIC -Wno-deprecated-copy)

add_executable(hinf_gains src/main.cpp)
target_link_libraries(hinf_gains PRIVATE hinf_gains_lib)

find_package(benchmark QUIET)
if(benchmark_FOUND AND NOT CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  add_executable(hinf_gains_bench bench/hinf_gains_bench.cpp)
  target_link_libraries(hinf_gains_bench PRIVATE hinf_gains_lib benchmark::benchmark)
  target_compile_definitions(hinf_gains_bench PRIVATE
    HINF_DESIGNS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../config/designs")
endif()
