# Host side of the Cortex-M4 ISR replay (tests/target/): the recorder and its up-to-date check.
#   isr_record                    emulator + the REAL firmware app (host build), records every
#                                 HAL-contract input/output per ISR and per main-loop call
#   isr_vectors.up_to_date        re-records into the build tree; fails if the checked-in
#                                 tests/target/replay/isr_vectors.h differs     (label unit)
#   isr_vectors_regen (target)    rewrites the checked-in header on purpose:
#                                 cmake --build build/host --target isr_vectors_regen
# The recorded run: the paper scenario (Fig. 4 set-up: reference (31) in rpm, load (32),
# perturbation (33), noise), HINF_REPLAY_DURATION_S from the start through the offset
# calibration, the alignment and RUN (0.3 s) into the reference's first change (0.5 s), once per
# entry NAME:ANGLE of HINF_REPLAY_DESIGNS (paper runs on its table's 359 mH motor, see hil).
if(NOT TARGET hinf_fw_app OR NOT TARGET hinf_sim)
  return()
endif()
set(HINF_REPLAY_DESIGNS "pi:true;paper:estimated;robust:estimated;robust_adapt:estimated" CACHE STRING
    "Firmware designs recorded for the Cortex-M4 ISR replay")
set(HINF_REPLAY_ANGLE "true" CACHE STRING "Angle source of the recorded runs")
set(HINF_REPLAY_DURATION_S "0.56" CACHE STRING "Length of the recorded runs (s)")
set(HINF_REPLAY_SCENARIO ${PROJECT_SOURCE_DIR}/config/scenarios/fig4_hinf_nominal.toml)
set(HINF_REPLAY_HEADER ${PROJECT_SOURCE_DIR}/tests/target/replay/isr_vectors.h)

add_executable(isr_record isr_record.cpp)
target_include_directories(isr_record PRIVATE ${PROJECT_SOURCE_DIR}/tests/target)
target_link_libraries(isr_record PRIVATE hinf_sim hinf_fw_app hinf_host_options)

set(_args --scenario ${HINF_REPLAY_SCENARIO} --duration ${HINF_REPLAY_DURATION_S} --angle ${HINF_REPLAY_ANGLE})
foreach(_d IN LISTS HINF_REPLAY_DESIGNS)
  list(APPEND _args --design ${_d})
endforeach()
add_custom_target(isr_vectors_regen
  COMMAND isr_record ${_args} --out ${HINF_REPLAY_HEADER}
  COMMENT "Re-recording the ISR replay vectors (tests/target/replay/isr_vectors.h)"
  VERBATIM)
add_test(NAME isr_vectors.up_to_date
  COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:isr_record>;${_args};--out"
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/isr_vectors.h -DREF=${HINF_REPLAY_HEADER}
          "-DWHAT=ISR replay vectors" -DREGEN=isr_vectors_regen
          -P ${PROJECT_SOURCE_DIR}/cmake/CheckUpToDate.cmake)
set_tests_properties(isr_vectors.up_to_date PROPERTIES LABELS unit TIMEOUT 120)
