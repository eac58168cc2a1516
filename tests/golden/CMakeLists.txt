# Golden vectors for the Cortex-M4 target test (tests/target/).
#   golden_gen             runs the HOST build of hinf_fw on fixed inputs and writes the header
#   golden.up_to_date      regenerates into the build tree; fails if it differs from the
#                          checked-in tests/target/golden/golden_vectors.h          (label unit)
#   GoldenReplay.*         replays the checked-in header through the target's checker (label unit)
#   golden_regen (target)  rewrites the checked-in header on purpose:
#                          cmake --build build/host --target golden_regen
set(HINF_TARGET_TEST_DIR ${PROJECT_SOURCE_DIR}/tests/target)
set(HINF_GOLDEN_HEADER ${HINF_TARGET_TEST_DIR}/golden/golden_vectors.h)

add_executable(golden_gen golden_gen.cpp)
target_include_directories(golden_gen PRIVATE ${HINF_TARGET_TEST_DIR} ${PROJECT_SOURCE_DIR}/tools/config/include)  # config/exit_codes.h
target_link_libraries(golden_gen PRIVATE hinf_fw hinf_host_options)

add_test(NAME golden.up_to_date
  COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:golden_gen>"
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/golden_vectors.h -DREF=${HINF_GOLDEN_HEADER}
          "-DWHAT=golden vectors" -DREGEN=golden_regen
          -P ${PROJECT_SOURCE_DIR}/cmake/CheckUpToDate.cmake)
set_tests_properties(golden.up_to_date PROPERTIES LABELS unit)

add_custom_target(golden_regen
  COMMAND golden_gen ${HINF_GOLDEN_HEADER}
  COMMENT "Regenerating the checked-in golden vectors from the host build"
  VERBATIM)

add_executable(golden_replay_tests replay_test.cpp ${HINF_TARGET_TEST_DIR}/golden_check.cpp)
target_include_directories(golden_replay_tests PRIVATE ${HINF_TARGET_TEST_DIR})
target_link_libraries(golden_replay_tests PRIVATE hinf_fw hinf_host_options GTest::gtest_main)
gtest_discover_tests(golden_replay_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
