# Host tests. Each subfolder is a suite with its own CTest label:
#   unit/   fixed-point core and FOC transforms vs double-precision references      (label unit)
#   gains/  offline gain-table generator                                          (label gains)
#   sim/    emulator validation and closed-loop scenarios                          (label sim)
#   faults/ fault injection against the firmware protections                      (label faults)
#   golden/ golden vectors: generation and up-to-date check                       (label unit)
#   proto/  framed protocol, host codec, end to end                               (labels unit, sim)
#   config/ the config files' schemas and readers: one message per mistake         (label config)
# tests/target/ is built by the cm4 preset (QEMU), not here.
find_package(GTest REQUIRED)
include(GoogleTest)

foreach(suite unit sim golden proto faults config ref_law)
  add_subdirectory(${suite})
endforeach()
# The gain tool's own tests need the tool built in this tree; a tree given a prebuilt one
# (HINF_GAIN_TOOL) tests the firmware, the emulator and the config readers only.
if(TARGET hinf_gains_lib)
  add_subdirectory(gains)
else()
  message(STATUS "tests/gains: not built (HINF_GAIN_TOOL=${HINF_GAIN_TOOL} is prebuilt; its tests run in the tree that builds it)")
endif()
# libFuzzer targets (label fuzz): only in the fuzz preset (clang), see tests/fuzz/CMakeLists.txt.
option(HINF_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; the fuzz preset sets it)" OFF)
if(HINF_FUZZ)
  add_subdirectory(fuzz)
endif()
# Host half of the Cortex-M4 ISR replay (recorder + up-to-date check of tests/target/replay/).
add_subdirectory(target/replay_host)
# Every host program and script answers --help without doing its job; cmake --install into a
# prefix in the build tree and the programs answer from there (label unit). Python and install
# rules only: not repeated under the sanitizers (the same code paths, and seconds of the suite).
if(NOT HINF_SANITIZE AND TARGET hinf_gains)
  set(_help_programs $<TARGET_FILE:hinf_gains> $<TARGET_FILE:hinf_config> $<TARGET_FILE:golden_gen> $<TARGET_FILE:proto_vectors>)
  foreach(_t hil hil_bench isr_record)
    if(TARGET ${_t})
      list(APPEND _help_programs $<TARGET_FILE:${_t}>)
    endif()
  endforeach()
  add_test(NAME tools.help_everywhere COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/help_test.py --src ${PROJECT_SOURCE_DIR} -- ${_help_programs})
  set_tests_properties(tools.help_everywhere PROPERTIES LABELS unit TIMEOUT 120)
  add_test(NAME tools.install COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_test.py --cmake ${CMAKE_COMMAND}
           --build ${CMAKE_BINARY_DIR} --prefix ${CMAKE_CURRENT_BINARY_DIR}/install_prefix)
  set_tests_properties(tools.install PROPERTIES LABELS unit TIMEOUT 120)
endif()
