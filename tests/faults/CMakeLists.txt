# Fault-injection suite (label faults): every protection triggered by its injected fault
# (config/scenarios/faults/*.toml) through the scenario runner with the REAL firmware
# application (hinf_fw_app: design pi, angle true). Prints the faults x latency x peak table.
if(NOT TARGET hinf_sim OR NOT TARGET hinf_fw_app)
  return()
endif()
add_executable(faults_tests faults_test.cpp)
target_link_libraries(faults_tests PRIVATE hinf_sim hinf_fw_app hinf_host_options GTest::gtest_main)
target_compile_definitions(faults_tests PRIVATE HINF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(faults_tests PROPERTIES LABELS faults DISCOVERY_TIMEOUT 60)

# The same faults at several operating points (fault_matrix_test.cpp, ~230 points of ~40 ms each):
# four ctest entries (gtest shards) that run in parallel; one process per point would cost more
# in start-up than the runs themselves.
add_executable(fault_matrix_tests fault_matrix_test.cpp)
target_link_libraries(fault_matrix_tests PRIVATE hinf_sim hinf_fw_app hinf_host_options GTest::gtest_main)
target_compile_definitions(fault_matrix_tests PRIVATE HINF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
if(HINF_SANITIZE)
  # under ASan/UBSan (about 10x slower) one operating point per kind: the sanitizers check the
  # code paths, the host preset checks the budgets at every point
  add_test(NAME faults.matrix.one_point_per_kind COMMAND fault_matrix_tests "--gtest_filter=*_1000rpm_seed7_t0*:*_750rpm_seed7_t0*")
  set_tests_properties(faults.matrix.one_point_per_kind PROPERTIES LABELS faults)
else()
  set(_shards 4)
  math(EXPR _last "${_shards} - 1")
  foreach(k RANGE ${_last})
    add_test(NAME faults.matrix.shard${k} COMMAND fault_matrix_tests)
    set_tests_properties(faults.matrix.shard${k} PROPERTIES LABELS faults
                         ENVIRONMENT "GTEST_TOTAL_SHARDS=${_shards};GTEST_SHARD_INDEX=${k}")
  endforeach()
endif()
