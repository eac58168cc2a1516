# Emulator validation (label sim): plant and peripherals against analytic solutions, timing
# contract, bad input; plus closed-loop runs of the scenario runner with the stand-in app.
# Under the sanitizer preset the long runs are shortened (same assertions): HINF_SIM_SHORT=1.
set(_sim_props LABELS sim)
if(HINF_SANITIZE)
  list(APPEND _sim_props ENVIRONMENT HINF_SIM_SHORT=1)
endif()

add_executable(sim_validation_tests
  sim_test_util.cpp
  validation_test.cpp
  timing_test.cpp
  config_test.cpp
)
target_link_libraries(sim_validation_tests PRIVATE hinf_sim hinf_host_options GTest::gtest_main)
target_compile_definitions(sim_validation_tests PRIVATE HINF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(sim_validation_tests PROPERTIES ${_sim_props} DISCOVERY_TIMEOUT 60)

# Closed loop through the runner with the stand-in application linked in (as in `hil`).
add_executable(sim_closed_loop_tests closed_loop_test.cpp)
target_link_libraries(sim_closed_loop_tests PRIVATE hinf_sim hinf_standin_app hinf_host_options GTest::gtest_main)
target_compile_definitions(sim_closed_loop_tests PRIVATE HINF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(sim_closed_loop_tests PROPERTIES ${_sim_props} DISCOVERY_TIMEOUT 60)

# The CLI: bad input gives a clear error and a non-zero exit.
add_test(NAME sim.hil_cli_unknown_key
  COMMAND ${CMAKE_COMMAND} -DHIL=$<TARGET_FILE:hil> -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/cli
          -P ${CMAKE_CURRENT_SOURCE_DIR}/hil_cli_test.cmake)
set_tests_properties(sim.hil_cli_unknown_key PROPERTIES LABELS sim)
# Exit status per outcome (needs the real firmware: fault names and the refused angle source).
if(HINF_SIM_APP STREQUAL "hinf_fw_app")
  add_test(NAME sim.hil_exit_status
    COMMAND ${CMAKE_COMMAND} -DHIL=$<TARGET_FILE:hil> -DHIL_BENCH=$<TARGET_FILE:hil_bench> -DSRC=${PROJECT_SOURCE_DIR}
            -DOUT=${CMAKE_CURRENT_BINARY_DIR}/exit_status -P ${CMAKE_CURRENT_SOURCE_DIR}/hil_exit_status_test.cmake)
  set_tests_properties(sim.hil_exit_status PROPERTIES LABELS sim TIMEOUT 60)
endif()
# SIGINT/SIGTERM on `hil run` (unpaced, and paced with --tcp): trace and metrics of what ran.
add_test(NAME sim.hil_signal_keeps_results
  COMMAND ${HINF_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/hil_signal_test.py --hil $<TARGET_FILE:hil> --src ${PROJECT_SOURCE_DIR}
          --out ${CMAKE_CURRENT_BINARY_DIR}/signal)
set_tests_properties(sim.hil_signal_keeps_results PROPERTIES LABELS sim TIMEOUT 60)
