# libFuzzer targets (issue 7 part 4), built only in the `fuzz` preset (clang,
# -fsanitize=fuzzer-no-link,address,undefined on everything; -fsanitize=fuzzer on the targets):
#   fuzz_frame_decoder   firmware/proto streaming decoder + COBS
#   fuzz_frames_handler  the framed command handler (firmware/app/frames.cpp), drive idle/running
#   fuzz_ascii           the ASCII console parser (firmware/app/commands.cpp), drive idle/running
#   fuzz_stream          text, frames and garbage mixed: a stop after any of it is answered and acts
#   fuzz_gain_table      gain-table loader/verifier (control/gain_table.h) + interpolation
# Each has a checked-in seed corpus in corpus/<target>/ (tools: make_corpus.py) and a ctest entry
# fuzz.<target> (label fuzz) that runs it for HINF_FUZZ_SECONDS; new inputs go to the build tree.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "HINF_FUZZ needs clang (libFuzzer): use the fuzz preset (cmake --preset fuzz)")
endif()
# 5 targets x 10 s from the committed corpus (each input runs 3-6x faster than with the old run state)
set(HINF_FUZZ_SECONDS 10 CACHE STRING "Seconds each fuzzer runs in ctest (-max_total_time)")

# The command fuzzers' cheap state: init() runs the boot check of every shipped gain table for
# each input. Its table walk is a fixed cost there, not coverage (fuzz_gain_table fuzzes the
# verifier itself, compiled in this directory with full instrumentation), so the firmware
# library's copy goes without comparison tracing (measured: tests/README.md "Fuzzing").
set_source_files_properties(${PROJECT_SOURCE_DIR}/firmware/control/gain_table.cpp
                            ${PROJECT_SOURCE_DIR}/firmware/drive/tables_check.cpp
                            ${PROJECT_SOURCE_DIR}/firmware/util/crc32.cpp
                            TARGET_DIRECTORY hinf_fw_control PROPERTIES COMPILE_OPTIONS "-fno-sanitize-coverage=trace-cmp")

add_custom_target(hinf_fuzzers)
function(hinf_fuzzer name max_len)
  add_executable(fuzz_${name} ${ARGN} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_help.cpp)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz_${name} PRIVATE hinf_host_options)
  add_dependencies(hinf_fuzzers fuzz_${name})
  set(work ${CMAKE_CURRENT_BINARY_DIR}/corpus_${name})
  file(MAKE_DIRECTORY ${work} ${CMAKE_CURRENT_BINARY_DIR}/artifacts)
  add_test(NAME fuzz.${name}
    COMMAND fuzz_${name} -max_total_time=${HINF_FUZZ_SECONDS} -max_len=${max_len} -timeout=10 -rss_limit_mb=2048
            -print_final_stats=1 -artifact_prefix=${CMAKE_CURRENT_BINARY_DIR}/artifacts/${name}-
            ${work} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 300)
endfunction()

hinf_fuzzer(frame_decoder 4096 fuzz_frame_decoder.cpp)
target_link_libraries(fuzz_frame_decoder PRIVATE hinf_fw_proto)

hinf_fuzzer(frames_handler 2048 fuzz_frames_handler.cpp fuzz_hal.cpp)
target_link_libraries(fuzz_frames_handler PRIVATE hinf_fw_app hinf_hal_host_nv)

hinf_fuzzer(ascii 2048 fuzz_ascii.cpp fuzz_hal.cpp)
target_link_libraries(fuzz_ascii PRIVATE hinf_fw_app hinf_hal_host_nv)

hinf_fuzzer(stream 2048 fuzz_stream.cpp fuzz_hal.cpp)
target_link_libraries(fuzz_stream PRIVATE hinf_fw_app hinf_hal_host_nv)

# the verifier's sources directly (hinf_fw_tables would also compile the generated tables)
hinf_fuzzer(gain_table 65536 fuzz_gain_table.cpp ${PROJECT_SOURCE_DIR}/firmware/control/gain_table.cpp
            ${PROJECT_SOURCE_DIR}/firmware/util/crc32.cpp ${PROJECT_SOURCE_DIR}/firmware/control/gain_interp.cpp)
target_include_directories(fuzz_gain_table PRIVATE ${PROJECT_SOURCE_DIR}/firmware)
