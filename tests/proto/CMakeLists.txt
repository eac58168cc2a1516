# The framed protocol (label unit): firmware/proto codec and decoder, the app's framed front end
# on the fake HAL of tests/unit, the Python codec (tools/hinfproto.py) against the C++ one, and
# (label sim) the end-to-end tests: tools/hinfctl.py driving `hil run --tcp` (commands, telemetry,
# the headless live plot) and `--pty` (the serial-port path).
add_executable(proto_tests proto_test.cpp)
target_link_libraries(proto_tests PRIVATE hinf_fw_proto hinf_host_options GTest::gtest_main)
gtest_discover_tests(proto_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

add_executable(frames_tests frames_test.cpp ${PROJECT_SOURCE_DIR}/tests/unit/fake_hal.cpp)
target_include_directories(frames_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/unit)
target_link_libraries(frames_tests PRIVATE hinf_fw_app hinf_hal_host_nv hinf_host_options GTest::gtest_main)
gtest_discover_tests(frames_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

# The command stream cannot go deaf; streamed keep-alive and speed commands (issue 14).
add_executable(stream_tests stream_test.cpp ${PROJECT_SOURCE_DIR}/tests/unit/fake_hal.cpp)
target_include_directories(stream_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/unit)
target_link_libraries(stream_tests PRIVATE hinf_fw_app hinf_hal_host_nv hinf_host_options GTest::gtest_main)
gtest_discover_tests(stream_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

# C++ <-> Python codec agreement (both directions).
add_executable(proto_vectors proto_vectors.cpp)
target_link_libraries(proto_vectors PRIVATE hinf_fw_proto hinf_fw_app hinf_host_options)  # (drive/state.cpp: the fault table)
target_include_directories(proto_vectors PRIVATE ${PROJECT_SOURCE_DIR}/tools/config/include)  # config/exit_codes.h
add_test(NAME proto.python_codec_matches_cpp
  COMMAND ${HINF_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_hinfproto.py $<TARGET_FILE:proto_vectors>)
set_tests_properties(proto.python_codec_matches_cpp PROPERTIES LABELS unit TIMEOUT 60)
# hinfctl without a drive: telemetry by field name, the link's capacity warning, usage errors
# (Python only: not repeated under the sanitizers).
if(NOT HINF_SANITIZE)
  add_test(NAME proto.hinfctl_offline COMMAND ${HINF_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_hinfctl.py)
  set_tests_properties(proto.hinfctl_offline PROPERTIES LABELS unit TIMEOUT 60)
endif()

# End to end: hil (the emulator with the real firmware app) exposes the stream on a loopback
# TCP port; hinfctl stops, sets a speed, starts, records telemetry and changes the speed.
if(TARGET hil AND HINF_SIM_APP STREQUAL "hinf_fw_app")  # the framed protocol is the firmware's
  add_test(NAME sim.hinfctl_end_to_end
    COMMAND ${HINF_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/e2e_test.py --hil $<TARGET_FILE:hil>
            --hinfctl ${PROJECT_SOURCE_DIR}/tools/hinfctl.py --src ${PROJECT_SOURCE_DIR} --out ${CMAKE_CURRENT_BINARY_DIR}/e2e)
  set_tests_properties(sim.hinfctl_end_to_end PROPERTIES LABELS sim TIMEOUT 120)
  add_test(NAME sim.hinfctl_pty
    COMMAND ${HINF_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/e2e_test.py --pty --hil $<TARGET_FILE:hil>
            --hinfctl ${PROJECT_SOURCE_DIR}/tools/hinfctl.py --src ${PROJECT_SOURCE_DIR} --out ${CMAKE_CURRENT_BINARY_DIR}/e2e)
  set_tests_properties(sim.hinfctl_pty PROPERTIES LABELS sim TIMEOUT 120)
  # two raw TCP clients: whole units, overlong lines discarded whole, one controlling client
  add_test(NAME sim.stream_bridge_clients
    COMMAND ${HINF_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/bridge_test.py --hil $<TARGET_FILE:hil>
            --src ${PROJECT_SOURCE_DIR} --out ${CMAKE_CURRENT_BINARY_DIR}/bridge)
  set_tests_properties(sim.stream_bridge_clients PROPERTIES LABELS sim TIMEOUT 60)
  if(NOT HINF_SANITIZE)  # the plot is Python and matplotlib; hil's bridge is checked by the two above
    add_test(NAME sim.hinfctl_plot
      COMMAND ${HINF_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/e2e_test.py --plot --hil $<TARGET_FILE:hil>
              --hinfctl ${PROJECT_SOURCE_DIR}/tools/hinfctl.py --src ${PROJECT_SOURCE_DIR} --out ${CMAKE_CURRENT_BINARY_DIR}/e2e)
    set_tests_properties(sim.hinfctl_plot PROPERTIES LABELS sim TIMEOUT 120)
  endif()
  # named parameters: dump/restore/save through hinfctl, and a restart over the saved flash file
  add_test(NAME sim.hinfctl_params
    COMMAND ${HINF_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/params_e2e_test.py --hil $<TARGET_FILE:hil>
            --hinfctl ${PROJECT_SOURCE_DIR}/tools/hinfctl.py --src ${PROJECT_SOURCE_DIR} --out ${CMAKE_CURRENT_BINARY_DIR}/params_e2e)
  set_tests_properties(sim.hinfctl_params PROPERTIES LABELS sim TIMEOUT 120)
endif()
