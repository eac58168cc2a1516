# Config files (label config): the schemas' reader, and every reader of a file kind giving the
# same message for the same mistake (the loaders of tools/config through hil, hinf_gains and
# hinf_config, as libraries and as programs).
add_executable(config_tests config_readers_test.cpp reader_test.cpp)
target_link_libraries(config_tests PRIVATE hinf_config_lib hinf_sim hinf_gains_design hinf_host_options GTest::gtest_main)
target_compile_definitions(config_tests PRIVATE
  HINF_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  HINF_CONFIG_TOOL="$<TARGET_FILE:hinf_config>"
  HINF_GAINS_TOOL="${HINF_GAINS_EXE}"
  HINF_HIL="$<TARGET_FILE:hil>")
add_dependencies(config_tests hinf_config hil)
if(TARGET hinf_gains)
  add_dependencies(config_tests hinf_gains)
endif()
gtest_discover_tests(config_tests PROPERTIES LABELS config DISCOVERY_TIMEOUT 60)

# The key reference in config/README.md is the schemas' (hinf_config readme --update rewrites it).
add_test(NAME config.readme_keys COMMAND hinf_config readme ${PROJECT_SOURCE_DIR}/config/README.md)
set_tests_properties(config.readme_keys PROPERTIES LABELS config)
