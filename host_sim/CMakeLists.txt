# host_sim: the cycle-by-cycle emulator (timer, ADC, break, inverter, PMSM), scenarios and the
# runner `hil`. Depends on hal/host (the emulated registers behind the HAL contract), the board
# constants and the config files' loaders (tools/config); the firmware application is linked into
# `hil` at link time.
# src/: the emulator (emulator.cpp), the config readers (config.cpp), fault injection (faults.cpp)
# and the scenario runner: runner.cpp runs one scenario through the parts beside it (run_plan,
# scenario_inputs, firmware_console, period_signals.h, run_metrics, trace_writer, progress_bar,
# plot, metrics_json); report.cpp is `hil report` (tolerance_report.cpp its `--suite tolerance`); outcome.cpp the run against its [expect].
add_library(hinf_sim STATIC
  src/emulator.cpp
  src/config.cpp
  src/faults.cpp
  src/runner.cpp
  src/run_plan.cpp
  src/scenario_inputs.cpp
  src/firmware_console.cpp
  src/run_metrics.cpp
  src/trace_writer.cpp
  src/inverter_record.cpp
  src/progress_bar.cpp
  src/plot.cpp
  src/metrics_json.cpp
  src/report.cpp
  src/tolerance_report.cpp
  src/outcome.cpp
  src/identify.cpp
)
# The inner loop (one exponential step per switching edge) is the emulator's cost: optimise it
# also in RelWithDebInfo/Debug-free builds. No -ffast-math: NaN detection must keep working.
# HINF_SIM_AVX2 (default off; opt in with -DHINF_SIM_AVX2=ON): emulator.cpp with the AVX2 (VEX)
# encoding, ~6 % faster on the emulator alone (three-operand instructions, fewer register moves).
# The same bits as the default build: no FMA (-mno-fma) and no contraction (-ffp-contract=off), so
# every operation is the same IEEE double operation. Off by default so that a build runs on any
# x86-64 (a binary built with it stops with SIGILL on a CPU without AVX2).
option(HINF_SIM_AVX2 "Build the emulator core with AVX2 encoding (same results; needs an AVX2 CPU to run)" OFF)
if(NOT CMAKE_BUILD_TYPE STREQUAL "Debug")
  set(_hinf_emu_opts -O3 -fno-math-errno)
  if(HINF_SIM_AVX2)
    list(APPEND _hinf_emu_opts -mavx2 -mno-fma -ffp-contract=off)
  endif()
  set_source_files_properties(src/emulator.cpp PROPERTIES COMPILE_OPTIONS "${_hinf_emu_opts}")
  # the per-period parts of the runner
  set_source_files_properties(src/runner.cpp src/scenario_inputs.cpp src/trace_writer.cpp standin/standin_app.cpp
                              PROPERTIES COMPILE_OPTIONS "-O3;-fno-math-errno")
endif()
target_include_directories(hinf_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hinf_sim
  PUBLIC hinf_hal_host hinf_board_config hinf_config_lib
  PRIVATE hinf_host_options)

# Stand-in "firmware" application (host test scaffolding, double precision) written only against
# the HAL contract: PI current loops + speed PI on the position-sensor angle. It validates the
# emulator independently of the firmware (tests/sim closed-loop tests); `hil` links the real
# firmware application (hinf_fw_app: designs pi, paper, robust) unless HINF_SIM_APP says otherwise.
add_library(hinf_standin_app STATIC standin/standin_app.cpp)
target_link_libraries(hinf_standin_app PRIVATE hinf_hal_contract hinf_board_config hinf_host_options)
set(HINF_SIM_APP hinf_fw_app CACHE STRING "Library that provides hinf::app::{init,isr_adc_eoc,background} for hil")
set_property(CACHE HINF_SIM_APP PROPERTY STRINGS hinf_standin_app hinf_fw_app)  # hinf_fw_app: the real firmware (firmware/app)

# --tcp/--pty stream bridge (app/stream_bridge.*): uses the firmware's frame codec (hinf_fw_proto).
add_library(hinf_stream_bridge STATIC app/stream_bridge.cpp app/stream_units.cpp)
target_include_directories(hinf_stream_bridge PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/app)
target_link_libraries(hinf_stream_bridge PUBLIC hinf_sim PRIVATE hinf_fw_proto hinf_host_options)

add_executable(hil app/hil_main.cpp)
target_link_libraries(hil PRIVATE hinf_sim hinf_stream_bridge ${HINF_SIM_APP} hinf_host_options)
target_compile_definitions(hil PRIVATE
  HINF_PYTHON_PATH="${HINF_PYTHON}"
  HINF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# cmake --install: hil, its plot script and the shipped config files (the default scenarios of
# `hil report`, the motors, boards and designs they name) under <prefix>/share/hinf-drive.
include(GNUInstallDirs)
install(TARGETS hil RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(PROGRAMS plot/plot_run.py DESTINATION ${CMAKE_INSTALL_DATADIR}/hinf-drive)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/ DESTINATION ${CMAKE_INSTALL_DATADIR}/hinf-drive/config)

# Benchmark (not a test): the 10 s paper scenario, prints the real-time factor.
add_executable(hil_bench app/hil_bench.cpp)
target_link_libraries(hil_bench PRIVATE hinf_sim ${HINF_SIM_APP} hinf_host_options)
target_compile_definitions(hil_bench PRIVATE HINF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
