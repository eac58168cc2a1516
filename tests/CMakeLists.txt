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

foreach(suite unit gains sim golden proto faults config ref_law)
  add_subdirectory(${suite})
endforeach()
# libFuzzer targets (label fuzz): only in the fuzz preset (clang), see tests/fuzz/CMakeLists.txt.
option(HINF_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; the fuzz preset sets it)" OFF)
if(HINF_FUZZ)
  add_subdirectory(fuzz)
endif()
# Host half of the Cortex-M4 ISR replay (recorder + up-to-date check of tests/target/replay/).
add_subdirectory(target/replay_host)
