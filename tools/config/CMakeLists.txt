# tools/config: the config files' schemas and their strict reader (C++17, toml++), and the
# `hinf_config` tool (the firmware's motor/board constants, the key reference). Built as part of
# the host tree, or standalone with the host compiler (the cm4 cross build builds it this way
# through ExternalProject_Add, see firmware/CMakeLists.txt; tools/hinf_gains includes it):
#   cmake -S tools/config -B build/hinf_config_host && cmake --build build/hinf_config_host
cmake_minimum_required(VERSION 3.25)
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  project(hinf_config LANGUAGES CXX)
  set(CMAKE_CXX_STANDARD 17)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  set(CMAKE_CXX_EXTENSIONS OFF)
  if(NOT CMAKE_BUILD_TYPE)
    set(CMAKE_BUILD_TYPE Release)
  endif()
endif()
if(NOT TARGET hinf_host_options)
  add_library(hinf_host_options INTERFACE)
  target_compile_options(hinf_host_options INTERFACE -Wall -Wextra)
endif()

find_package(tomlplusplus REQUIRED)

add_library(hinf_config_lib STATIC
  src/reader.cpp
  src/schemas.cpp
  src/motor.cpp
  src/board.cpp
  src/header.cpp
)
target_include_directories(hinf_config_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  # the gain-table format's limits (control/gain_table.h) bound the design files' grid
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../../firmware)
target_link_libraries(hinf_config_lib PRIVATE tomlplusplus::tomlplusplus hinf_host_options)

add_executable(hinf_config app/main.cpp)
target_link_libraries(hinf_config PRIVATE hinf_config_lib hinf_host_options)

# Start-up code (a file is read once), built in every preset's tree: -O1 cuts the compile time
# of the library and the tool from 18.6 s (-O3) to 11.1 s of CPU.
target_compile_options(hinf_config_lib PRIVATE -O1)
target_compile_options(hinf_config PRIVATE -O1)
