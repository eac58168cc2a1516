# Cortex-M4 target tests (cm4 build only): the QEMU test image for mps2-an386, its ctests and the
# instruction counts. The image links the cm4 build of the real firmware library hinf_fw (the
# same sources as the host build) and replays the golden vectors the host build produced.
#
#   hinf_target_tests.elf   the image (part of `all`); map file hinf_target_tests.map; the build
#                           prints a size report of the image and of the firmware library
#   target.golden           every golden case bit-identical to the host build      (label target)
#   target.selftest_*       the checker and the fault handler really fail           (label target)
#   target.icount_caps      per-routine instruction counts within caps (icount_caps.toml)
#   icount (target)         the instruction-count report: cmake --build build/cm4 --target icount
# Both instruction counts (per routine here, per ISR call on the replay below) are icount.py's.
set(HINF_IMAGE hinf_target_tests)
set(HINF_LINKER_SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/mps2_an386.ld)

add_executable(${HINF_IMAGE}
  startup.cpp
  semihosting.cpp
  golden_check.cpp
  icount_harness.cpp
  main.cpp
)
set_target_properties(${HINF_IMAGE} PROPERTIES SUFFIX .elf LINK_DEPENDS ${HINF_LINKER_SCRIPT})
target_include_directories(${HINF_IMAGE} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(${HINF_IMAGE} PRIVATE hinf_fw hinf_cpu_cm4 hinf_firmware_options)
target_link_options(${HINF_IMAGE} PRIVATE
  -T${HINF_LINKER_SCRIPT} -nostartfiles --specs=nano.specs
  -Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/${HINF_IMAGE}.map -Wl,--print-memory-usage)

# Size report, printed by every build of the image: the image per section, then the firmware
# library per object (text = code + constants, data = initialised RAM, bss = zeroed RAM).
add_custom_command(TARGET ${HINF_IMAGE} POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E echo "== size: $<TARGET_FILE_NAME:${HINF_IMAGE}> (per section) =="
  COMMAND ${CMAKE_SIZE} -A $<TARGET_FILE:${HINF_IMAGE}>
  COMMAND ${CMAKE_COMMAND} -E echo "== size: $<TARGET_FILE_NAME:${HINF_IMAGE}> (text/data/bss) =="
  COMMAND ${CMAKE_SIZE} -B $<TARGET_FILE:${HINF_IMAGE}>
  COMMAND ${CMAKE_COMMAND} -E echo "== size: $<TARGET_FILE_NAME:hinf_fw> (Cortex-M4, per object and total) =="
  COMMAND ${CMAKE_SIZE} -B -t $<TARGET_FILE:hinf_fw>
  COMMENT "Size report"
  VERBATIM)

find_program(HINF_QEMU_ARM qemu-system-arm)
if(NOT HINF_QEMU_ARM)
  message(WARNING "qemu-system-arm not found: the target tests (label target) are not registered "
                  "(Debian: apt-get install qemu-system-arm)")
  return()
endif()

# The machine and semihosting options of every run (SYS_EXIT_EXTENDED makes QEMU's exit status
# the image's exit code).
set(HINF_QEMU_ARGS -M mps2-an386 -nographic -monitor none -semihosting-config enable=on,target=native)

add_test(NAME target.golden
  COMMAND ${HINF_QEMU_ARM} ${HINF_QEMU_ARGS} -kernel $<TARGET_FILE:${HINF_IMAGE}>)
set_tests_properties(target.golden PROPERTIES LABELS target TIMEOUT 60)

# The failure paths must fail: a flipped expected bit -> exit 1 naming the case; an undefined
# instruction -> HardFault handler -> exit 3.
add_test(NAME target.selftest_corrupt
  COMMAND ${CMAKE_COMMAND} -DQEMU=${HINF_QEMU_ARM} "-DARGS=${HINF_QEMU_ARGS}"
          -DIMAGE=$<TARGET_FILE:${HINF_IMAGE}> -DMODE=corrupt -DEXPECT_RC=1
          "-DEXPECT_OUTPUT=MISMATCH sincos\\[7\\]"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/run_qemu.cmake)
add_test(NAME target.selftest_fault
  COMMAND ${CMAKE_COMMAND} -DQEMU=${HINF_QEMU_ARM} "-DARGS=${HINF_QEMU_ARGS}"
          -DIMAGE=$<TARGET_FILE:${HINF_IMAGE}> -DMODE=fault -DEXPECT_RC=3
          "-DEXPECT_OUTPUT=HARDFAULT pc=0x"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/run_qemu.cmake)
set_tests_properties(target.selftest_corrupt target.selftest_fault PROPERTIES LABELS target TIMEOUT 60)

# Instruction counts (QEMU execution trace of the translation blocks; see icount.py).
if(HINF_PYTHON)
  set(HINF_ICOUNT_CMD ${HINF_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/icount.py routines
      --qemu ${HINF_QEMU_ARM} --nm ${HINF_ARM_NM} --image $<TARGET_FILE:${HINF_IMAGE}>
      --workdir ${CMAKE_CURRENT_BINARY_DIR}/icount)
  add_custom_target(icount
    COMMAND ${HINF_ICOUNT_CMD} --caps ${CMAKE_CURRENT_SOURCE_DIR}/icount_caps.toml --no-fail
            --report ${CMAKE_CURRENT_BINARY_DIR}/icount/icount.md
    DEPENDS ${HINF_IMAGE}
    COMMENT "Cortex-M4 instruction counts per routine (QEMU trace)"
    USES_TERMINAL VERBATIM)
  add_test(NAME target.icount_caps
    COMMAND ${HINF_ICOUNT_CMD} --caps ${CMAKE_CURRENT_SOURCE_DIR}/icount_caps.toml)
  set_tests_properties(target.icount_caps PROPERTIES LABELS target TIMEOUT 120)
else()
  message(WARNING "No usable Python (HINF_PYTHON): the icount target and target.icount_caps are disabled")
endif()

# ==== ISR replay (issue 6, part 4): the firmware ISR path on the recorded emulator inputs ====
#   hinf_isr_replay.elf     QEMU image: the Cortex-M4 build of hinf_fw_app + the replay HAL
#                           (replay_hal.cpp) on replay/isr_vectors.h (recorded by the host build,
#                           tests/target/replay_host/; checked in)
#   target.isr_replay           every ISR output and stream byte bit-identical to the host
#   target.isr_replay_corrupt   one flipped expected bit -> exit 1 naming the period
#   target.isr_icount           instructions per isr_adc_eoc call (icount.py isr); fails above
#                               HINF_ISR_ICOUNT_MAX to the compare write or HINF_ISR_TOTAL_MAX in all,
#                               or above HINF_ISR_CYCLES_MAX estimated STM32G431 cycles in all
#   isr_icount (target)         the same measurement as a report: build/.../isr_icount/isr_icount.md
# Built only when HINF_BOARD is the board the vectors were recorded with and the firmware library
# carries every design (HINF_FW_DESIGNS).
set(HINF_ISR_VECTORS ${CMAKE_CURRENT_SOURCE_DIR}/replay/isr_vectors.h)
# The CI gates are the measured maxima of the recorded designs (pi, paper, robust; README.md,
# Performance) plus ~5 %, so a regression fails while a compiler update's scheduling noise does
# not. Measured: ADC -> compare 1245 (pi), whole call 1530 (robust), 2883 cycles (pi). The issue
# "Speed" asks for 900 / 1200 and is open.
# ADC sample -> compare values: the latency that matters for the laws' one-period delay
# (1310 instructions, about 8 us at 170 MHz with the ISR in CCM SRAM, backend.h).
set(HINF_ISR_ICOUNT_MAX 1310 CACHE STRING
    "CI gate: maximum Cortex-M4 instructions from ISR entry to the return of the compare write (ADC -> compare values)")
# The whole ISR also carries the laws' state update after the compare write: gated for CPU time.
set(HINF_ISR_TOTAL_MAX 1605 CACHE STRING "CI gate: maximum Cortex-M4 instructions per whole ISR call")
# The same call in cycles on the STM32G431 at 170 MHz (icount.py's CycleModel, every flash access
# missing the ART caches, with the interrupt entry, return and handler): 3030 cycles = 17.8 us,
# 36 % of the 50 us period; the rest is the main loop's.
set(HINF_ISR_CYCLES_MAX 3030 CACHE STRING "CI gate: maximum estimated STM32G431 cycles per whole ISR call (art_miss)")
# robust_adapt (the design with the R and L estimators, its own STM32 image: hal/stm32g4/README.md)
# is about twice as heavy: its own three gates, ADC -> compare, whole call, cycles (the same rule:
# its measured maxima 2347, 2946, 6781 plus ~5 %).
set(HINF_ISR_GATES_ROBUST_ADAPT "2465,3095,7120" CACHE STRING "CI gates of robust_adapt: ADC -> compare,whole call,cycles")
# paper and robust below the shared gates: their own (measured maxima paper 1061, 1310, 2400;
# robust 1240, 1530, 2613; plus ~5 %), so the work moved off their ADC -> compare path stays off.
set(HINF_ISR_GATES_PAPER "1115,1375,2520" CACHE STRING "CI gates of paper: ADC -> compare,whole call,cycles")
set(HINF_ISR_GATES_ROBUST "1300,1605,2745" CACHE STRING "CI gates of robust: ADC -> compare,whole call,cycles")
block()
  file(STRINGS ${HINF_ISR_VECTORS} _rec_board REGEX "^inline constexpr char kBoardName\\[\\] = ")
  string(REGEX REPLACE ".*= \"([^\"]*)\".*" "\\1" _rec_board "${_rec_board}")
  file(STRINGS ${HINF_BOARD} _cur_board REGEX "^name *= *\"")
  string(REGEX REPLACE "^name *= *\"([^\"]*)\".*" "\\1" _cur_board "${_cur_board}")
  if(NOT _rec_board STREQUAL _cur_board)
    message(STATUS "ISR replay: vectors recorded for board '${_rec_board}', HINF_BOARD is '${_cur_board}': replay not built")
  elseif(NOT HINF_FW_DESIGNS STREQUAL "${HINF_ALL_DESIGNS}")
    message(STATUS "ISR replay: it replays every design, HINF_FW_DESIGNS is '${HINF_FW_DESIGNS}': replay not built")
  else()
    add_executable(hinf_isr_replay startup.cpp semihosting.cpp golden_check.cpp replay_hal.cpp isr_replay_main.cpp)
    set_target_properties(hinf_isr_replay PROPERTIES SUFFIX .elf LINK_DEPENDS ${HINF_LINKER_SCRIPT})
    target_include_directories(hinf_isr_replay PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(hinf_isr_replay PRIVATE hinf_fw_app hinf_fw hinf_cpu_cm4 hinf_firmware_options)
    target_link_options(hinf_isr_replay PRIVATE
      -T${HINF_LINKER_SCRIPT} -nostartfiles --specs=nano.specs
      -Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/hinf_isr_replay.map)
    add_test(NAME target.isr_replay
      COMMAND ${HINF_QEMU_ARM} ${HINF_QEMU_ARGS} -kernel $<TARGET_FILE:hinf_isr_replay>)
    set_tests_properties(target.isr_replay PROPERTIES LABELS target TIMEOUT 120
                         PASS_REGULAR_EXPRESSION "ISR REPLAY OK" FAIL_REGULAR_EXPRESSION "MISMATCH")
    add_test(NAME target.isr_replay_corrupt
      COMMAND ${CMAKE_COMMAND} -DQEMU=${HINF_QEMU_ARM} "-DARGS=${HINF_QEMU_ARGS}"
              -DIMAGE=$<TARGET_FILE:hinf_isr_replay> -DMODE=corrupt -DEXPECT_RC=1
              "-DEXPECT_OUTPUT=MISMATCH [a-z]+ period 5000"
              -P ${CMAKE_CURRENT_SOURCE_DIR}/run_qemu.cmake)
    set_tests_properties(target.isr_replay_corrupt PROPERTIES LABELS target TIMEOUT 120)
    if(HINF_PYTHON)
      # the flashable image of the same board places each function in CCM SRAM or flash (cycle estimate)
      get_filename_component(_placement ${HINF_BOARD} NAME_WE)
      set(_placement hinf_${_placement})
      set(_isr_icount ${HINF_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/icount.py isr --qemu ${HINF_QEMU_ARM}
          --nm ${HINF_ARM_NM} --image $<TARGET_FILE:hinf_isr_replay> --workdir ${CMAKE_CURRENT_BINARY_DIR}/isr_icount
          --max ${HINF_ISR_ICOUNT_MAX} --total-max ${HINF_ISR_TOTAL_MAX}
          --objdump ${HINF_ARM_OBJDUMP} --placement $<TARGET_FILE:${_placement}> --cycles-max ${HINF_ISR_CYCLES_MAX}
          --design-gate robust_adapt=${HINF_ISR_GATES_ROBUST_ADAPT} --design-gate paper=${HINF_ISR_GATES_PAPER}
          --design-gate robust=${HINF_ISR_GATES_ROBUST})
      add_test(NAME target.isr_icount COMMAND ${_isr_icount})
      set_tests_properties(target.isr_icount PROPERTIES LABELS target TIMEOUT 900)
      add_custom_target(isr_icount
        COMMAND ${_isr_icount} --no-fail --report ${CMAKE_CURRENT_BINARY_DIR}/isr_icount/isr_icount.md
        DEPENDS hinf_isr_replay ${_placement}
        COMMENT "Cortex-M4 instructions and estimated STM32G431 cycles per ISR call on the recorded replay (QEMU trace)"
        USES_TERMINAL VERBATIM)
    endif()
  endif()
endblock()
# ==== end ISR replay ====
