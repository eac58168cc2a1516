# Offline gain-table generator (tools/hinf_gains): solvers, checks, table format, golden output,
# bad input. Label `gains`.
add_executable(gains_tests
  solver_test.cpp
  paper_test.cpp
  table_test.cpp
  input_test.cpp
  golden_test.cpp
  robust_test.cpp
)
target_link_libraries(gains_tests PRIVATE hinf_gains_lib GTest::gtest_main)
target_compile_definitions(gains_tests PRIVATE
  HINF_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  HINF_GAINS_TOOL="$<TARGET_FILE:hinf_gains>"
  HINF_GAINS_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
add_dependencies(gains_tests hinf_gains)
if(TARGET hinf_fw_tables)  # HINF_GAIN_TABLES (firmware/CMakeLists.txt)
  # The generated headers, as the firmware build sees them.
  target_sources(gains_tests PRIVATE generated_tables_test.cpp)
  target_link_libraries(gains_tests PRIVATE hinf_fw_tables)
  target_include_directories(gains_tests PRIVATE ${CMAKE_BINARY_DIR}/generated)
  add_dependencies(gains_tests hinf_gain_tables)
endif()
gtest_discover_tests(gains_tests PROPERTIES LABELS gains DISCOVERY_TIMEOUT 60)

# Regenerate the golden output on purpose:  cmake --build <dir> --target gains_update_golden
add_custom_target(gains_update_golden
  COMMAND hinf_gains ${PROJECT_SOURCE_DIR}/config/designs/paper.toml
          --out-dir ${CMAKE_CURRENT_SOURCE_DIR}/golden --quiet
  DEPENDS hinf_gains
  COMMENT "Regenerating tests/gains/golden/ from config/designs/paper.toml"
  VERBATIM)
