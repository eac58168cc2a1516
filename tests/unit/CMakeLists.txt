add_executable(unit_tests
  fixed_test.cpp
  angle_test.cpp
  foc_test.cpp
)
target_link_libraries(unit_tests PRIVATE hinf_fw hinf_host_options GTest::gtest_main)
gtest_discover_tests(unit_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

# Control law groundwork (firmware/control): reference, feedforward, gain interpolation.
add_executable(control_tests reference_test.cpp feedforward_test.cpp gain_interp_test.cpp)
target_link_libraries(control_tests PRIVATE hinf_fw_control hinf_host_options GTest::gtest_main)
gtest_discover_tests(control_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

# The firmware application on a test-only HAL back end that records the call order.
# (bfp_test.cpp: fixed/bfp.cpp is built with the main-loop sources of hinf_fw_app, kept out of the
# core library whose code the STM32 image runs from CCM)
add_executable(app_tests app_test.cpp params_test.cpp sync_test.cpp fake_hal.cpp bfp_test.cpp)
target_link_libraries(app_tests PRIVATE hinf_fw_app hinf_hal_host_nv hinf_host_options GTest::gtest_main)
gtest_discover_tests(app_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

# The drive's period (firmware/drive/step.h) as a pure function, with no HAL linked.
add_executable(drive_tests drive_step_test.cpp)
target_link_libraries(drive_tests PRIVATE hinf_fw_app hinf_host_options GTest::gtest_main)
gtest_discover_tests(drive_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

# Closed loop in the emulator with the real firmware app (source in tests/sim/, label sim;
# registered here so tests/sim/CMakeLists.txt, owned by the emulator, stays untouched).
if(TARGET hinf_sim)
  add_executable(fw_closed_loop_tests ${PROJECT_SOURCE_DIR}/tests/sim/fw_closed_loop_test.cpp
                                     ${PROJECT_SOURCE_DIR}/tests/sim/fw_hinf_test.cpp fault_names_test.cpp
                                     ${PROJECT_SOURCE_DIR}/tests/sim/fw_identify_test.cpp
                                     ${PROJECT_SOURCE_DIR}/tests/sim/fw_adapt_test.cpp)
  target_link_libraries(fw_closed_loop_tests PRIVATE hinf_sim hinf_fw_app hinf_host_options GTest::gtest_main)
  target_compile_definitions(fw_closed_loop_tests PRIVATE HINF_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                      HINF_TEST_OUT_DIR="${CMAKE_CURRENT_BINARY_DIR}")
  set(_fw_sim_props LABELS sim)
  if(HINF_SANITIZE)  # the long closed-loop runs shortened under the sanitizers (same assertions)
    list(APPEND _fw_sim_props ENVIRONMENT HINF_SIM_SHORT=1)
  endif()
  gtest_discover_tests(fw_closed_loop_tests PROPERTIES ${_fw_sim_props} DISCOVERY_TIMEOUT 60)
endif()

# The robust control law (firmware/control/robust_law.*) against its double-precision golden model.
add_executable(robust_law_tests robust_law_test.cpp golden_robust_law.cpp deadtime_test.cpp)
target_link_libraries(robust_law_tests PRIVATE hinf_fw_control hinf_host_options GTest::gtest_main)
gtest_discover_tests(robust_law_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

# The paper control law (firmware/control/paper_law.h) against its double-precision golden model.
find_package(tomlplusplus REQUIRED)
add_executable(paper_law_tests paper_law_test.cpp golden_paper_law.cpp)
target_link_libraries(paper_law_tests PRIVATE hinf_fw_tables hinf_fw_control tomlplusplus::tomlplusplus hinf_host_options
                      GTest::gtest_main)
target_compile_definitions(paper_law_tests PRIVATE HINF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(paper_law_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

# Trapping overflow debug mode (preset host-trap): saturating paths never wrap; a wrapping
# operation traps (death tests). Only in that mode (HINF_TRAP_OVERFLOW).
if(HINF_TRAP_OVERFLOW)
  add_executable(trap_tests trap_test.cpp)
  target_link_libraries(trap_tests PRIVATE hinf_fw hinf_host_options GTest::gtest_main)
  gtest_discover_tests(trap_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
endif()
