# STM32G431 back end of the HAL and the flashable images (cm4 build only).
#
# One image per board in HINF_STM32_BOARDS (default: the NUCLEO, below):
#   hinf_<board>.elf/.bin/.hex, hinf_<board>.map, hinf_<board>.size.md (size report; the build
#   FAILS when an image budget is exceeded: code <= 64 KiB, image <= 120 KiB, RAM <= 8 KiB)
#   flash_<board>   openocd: program <elf> verify reset exit
#   flash           the image of HINF_BOARD (the board the preset selects)
# Each image compiles its own control and application libraries (hinf_add_control_libraries,
# firmware/CMakeLists.txt) against the board's constants, so with its per-unit bases (HINF_BOARD:
# generated/board/board_config.h; every other board generated/boards/<board>/), and with the
# image's designs (generated/images/<image>/image/, from HINF_IMAGE_DESIGNS: `robust` unless the
# board's board.cmake names others; firmware/drive/image.h) and only their gain tables, made at
# the board's bases (generated/images/<image>/tables/). src/bases_check.cpp fails the link when a
# library has other bases than the image's board.
if(NOT TARGET hinf_fw_app)
  message(FATAL_ERROR "hal/stm32g4: the firmware application hinf_fw_app is not defined (firmware/CMakeLists.txt)")
endif()

# (default: the boards the shipped motor files fit; b_g431b_esc1's per-unit bases hold R <= 0.28 ohm
# with the 3.59 mH motor's other constants, the gain tool refuses its 4.3 ohm: README.md)
set(HINF_STM32_BOARDS "nucleo_g431rb_ihm07m1" CACHE STRING
    "Boards (config/boards/<board>.toml + hal/stm32g4/boards/<board>/) to build an STM32G431 image for")
set(HINF_STM32_IMAGE_DESIGNS "" CACHE STRING
    "The designs of every board image (empty: each board's HINF_IMAGE_DESIGNS, default robust), e.g. robust_adapt")
find_program(HINF_OPENOCD openocd)
set(HINF_STM32_LD ${CMAKE_CURRENT_SOURCE_DIR}/stm32g431xb.ld)
get_filename_component(_default_board ${HINF_BOARD} NAME_WE)

# hinf_stm32_image(<board> [VARIANT <name> DESIGNS <design>...]): the board's image hinf_<board>
# with the board's designs, or a variant hinf_<board>_<name> with the designs named.
function(hinf_stm32_image board)
  cmake_parse_arguments(arg "" "VARIANT" "DESIGNS" ${ARGN})
  set(_toml ${PROJECT_SOURCE_DIR}/config/boards/${board}.toml)
  set(_pins ${CMAKE_CURRENT_SOURCE_DIR}/boards/${board})
  if(NOT EXISTS ${_toml} OR NOT EXISTS ${_pins}/hal_board/pins.h OR NOT EXISTS ${_pins}/board.cmake)
    message(FATAL_ERROR "HINF_STM32_BOARDS: board '${board}' needs config/boards/${board}.toml, "
                        "hal/stm32g4/boards/${board}/hal_board/pins.h and hal/stm32g4/boards/${board}/board.cmake")
  endif()
  set(HINF_IMAGE_DESIGNS robust)  # the default; board.cmake may name others (firmware/drive/image.h)
  include(${_pins}/board.cmake)
  if(HINF_STM32_IMAGE_DESIGNS)
    set(HINF_IMAGE_DESIGNS ${HINF_STM32_IMAGE_DESIGNS})
  endif()
  set(_img hinf_${board})
  if(arg_VARIANT)
    set(HINF_IMAGE_DESIGNS ${arg_DESIGNS})
    set(_img hinf_${board}_${arg_VARIANT})
  endif()
  get_filename_component(_toml_real ${_toml} REALPATH)
  get_filename_component(_hinf_board_real ${HINF_BOARD} REALPATH)
  if(_toml_real STREQUAL _hinf_board_real)
    set(_cfg hinf_board_config)
    set(_gen ${CMAKE_BINARY_DIR}/generated)
  else()
    set(_gen ${CMAKE_BINARY_DIR}/generated/boards/${board})
    set(_cfg hinf_board_config_${board})
    if(NOT TARGET ${_cfg})
      hinf_config_header(board ${_toml} DIR ${_gen} SUFFIX _${board})  # firmware/CMakeLists.txt
    endif()
  endif()
  # the application and the control library, compiled against this board's constants (its
  # per-unit bases) with the image's designs and only their tables, made at this board's bases
  # (firmware/CMakeLists.txt; the default hinf_fw_app, which the QEMU replay links, carries every
  # design at HINF_BOARD's bases)
  string(REPLACE "hinf" "" _suffix ${_img})
  set(_app hinf_fw_app${_suffix})
  # source properties are per directory: the main-loop sources are -Os here too (firmware/CMakeLists.txt)
  set_source_files_properties(${HINF_FW_MAIN_LOOP_SOURCES} PROPERTIES COMPILE_OPTIONS "-Os")
  set_source_files_properties(${HINF_FW_O2_SOURCES} PROPERTIES COMPILE_OPTIONS "-O2")
  hinf_add_control_libraries(${_suffix} hinf_fw hinf_cpu_cm4 PROTO hinf_fw_proto BOARD ${_toml} BOARD_CONFIG ${_cfg}
                             DIR ${CMAKE_BINARY_DIR}/generated/images/${_img} DESIGNS ${HINF_IMAGE_DESIGNS})
  if(NOT _cfg STREQUAL "hinf_board_config")
    add_dependencies(${_app} hinf_board_header_${board})
    add_dependencies(hinf_fw_control${_suffix} hinf_board_header_${board})
  endif()
  if(NOT TARGET hinf_board_check${_suffix})
    # the board constants the application sees must belong to this pin map (src/board_check.cpp),
    # and the libraries the image links must have been compiled with this board's per-unit bases
    # (src/bases_check.cpp: a link-time check); compiled on the application's include path
    # with the board's own constants first
    add_library(hinf_board_check${_suffix} OBJECT src/board_check.cpp src/bases_check.cpp)
    target_include_directories(hinf_board_check${_suffix} BEFORE PRIVATE ${_gen} ${_pins} ${CMAKE_CURRENT_SOURCE_DIR}/include)
    target_link_libraries(hinf_board_check${_suffix} PRIVATE ${_app})
  endif()

  # the size check fails when a design the image leaves out is linked all the same
  set(_absent "")
  foreach(_d _re IN ZIP_LISTS HINF_ALL_DESIGNS HINF_ALL_DESIGN_SYMBOLS)
    if(NOT _d IN_LIST HINF_IMAGE_DESIGNS)
      list(APPEND _absent --absent ${_re})
    endif()
  endforeach()

  # (src/udivmoddi4.cpp: the 64-bit division of libgcc's __aeabi_*divmod, smaller than libgcc's;
  # main-loop code only divides in 64 bits)
  add_executable(${_img} src/startup.cpp src/main.cpp
                 src/hal_stm32g4.cpp src/nv_stm32g4.cpp src/udivmoddi4.cpp $<TARGET_OBJECTS:hinf_board_check${_suffix}>)
  # the back end is mostly start-up code (clock tree, peripherals): for size. Its ISR-path leaves
  # (ADC results, compare write) are a few loads and stores either way.
  set_source_files_properties(src/startup.cpp src/main.cpp src/hal_stm32g4.cpp src/nv_stm32g4.cpp src/udivmoddi4.cpp PROPERTIES COMPILE_OPTIONS "-Os")
  set_target_properties(${_img} PROPERTIES SUFFIX .elf LINK_DEPENDS ${HINF_STM32_LD})
  target_include_directories(${_img} BEFORE PRIVATE ${_gen} ${_pins} ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(${_img} PRIVATE ${_app} ${_cfg} hinf_hal_contract hinf_cpu_cm4 hinf_firmware_options)
  target_link_options(${_img} PRIVATE
    -T${HINF_STM32_LD} -nostartfiles --specs=nano.specs
    -Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/${_img}.map -Wl,--print-memory-usage)
  add_custom_command(TARGET ${_img} POST_BUILD
    COMMAND ${CMAKE_OBJCOPY} -O binary $<TARGET_FILE:${_img}> ${CMAKE_CURRENT_BINARY_DIR}/${_img}.bin
    COMMAND ${CMAKE_OBJCOPY} -O ihex $<TARGET_FILE:${_img}> ${CMAKE_CURRENT_BINARY_DIR}/${_img}.hex
    COMMAND ${HINF_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/size_check.py --size ${CMAKE_SIZE}
            --elf $<TARGET_FILE:${_img}> --report ${CMAKE_CURRENT_BINARY_DIR}/${_img}.size.md
            --nm ${HINF_ARM_NM} ${_absent}
    BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/${_img}.bin ${CMAKE_CURRENT_BINARY_DIR}/${_img}.hex
    COMMENT "${_img}: .bin, .hex, size report and budgets"
    VERBATIM)

  if(HINF_OPENOCD)
    string(REPLACE "hinf_" "flash_" _flash ${_img})
    add_custom_target(${_flash}
      COMMAND ${HINF_OPENOCD} ${HINF_OPENOCD_ARGS} -c "program $<TARGET_FILE:${_img}> verify reset exit"
      DEPENDS ${_img}
      COMMENT "Flashing ${_img}.elf with openocd (${board})"
      USES_TERMINAL VERBATIM)
    if(board STREQUAL _default_board AND NOT arg_VARIANT)
      add_custom_target(flash DEPENDS ${_flash})
    endif()
  endif()
  set_property(GLOBAL APPEND PROPERTY HINF_STM32_IMAGES ${_img})
endfunction()

set(_boards ${HINF_STM32_BOARDS})
if(NOT _default_board IN_LIST _boards)
  list(APPEND _boards ${_default_board})
endif()
foreach(_b IN LISTS _boards)
  hinf_stm32_image(${_b})
endforeach()
# the sensorless design that tolerates the motor's R and L errors (issue 16), as a variant of the
# default board's image: built and size-checked with every cm4 build ("Designs in an image")
hinf_stm32_image(${_default_board} VARIANT robust_adapt DESIGNS robust_adapt)
get_property(_images GLOBAL PROPERTY HINF_STM32_IMAGES)
if(NOT HINF_OPENOCD)
  message(WARNING "openocd not found: no flash targets (Debian: apt-get install openocd)")
endif()

# ctests (label target): each image within its budgets (the same check as the POST_BUILD step,
# so `ctest` reports it too), and the check really fails when a budget is exceeded.
foreach(_i IN LISTS _images)
  string(REPLACE "hinf_" "" _n ${_i})
  add_test(NAME stm32.size_budget.${_n}
    COMMAND ${HINF_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/size_check.py --size ${CMAKE_SIZE}
            --elf $<TARGET_FILE:${_i}> --report ${CMAKE_CURRENT_BINARY_DIR}/${_i}.size.md)
  set_tests_properties(stm32.size_budget.${_n} PROPERTIES LABELS target)
endforeach()
list(GET _boards 0 _b0)
add_test(NAME stm32.size_budget_selftest
  COMMAND ${HINF_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/size_check.py --size ${CMAKE_SIZE}
          --elf $<TARGET_FILE:hinf_${_b0}> --report ${CMAKE_CURRENT_BINARY_DIR}/selftest.size.md --code-max 1024)
set_tests_properties(stm32.size_budget_selftest PROPERTIES LABELS target PASS_REGULAR_EXPRESSION "BUDGET EXCEEDED.*code [0-9]+ B > 1024 B")

# stm32.bases_check_selftest (label target): the default board's image, its libraries unchanged,
# with src/bases_check.cpp compiled for another board (config/boards/) must fail to link, naming
# the bases token (the check of src/bases_check.cpp can fail). The test builds that image.
file(GLOB _board_files ${PROJECT_SOURCE_DIR}/config/boards/*.toml)
set(_other "")
foreach(_t IN LISTS _board_files)
  get_filename_component(_n ${_t} NAME_WE)
  if(NOT _n STREQUAL _default_board AND NOT _other)
    set(_other ${_t})
  endif()
endforeach()
if(_other)
  set(_st hinf_${_default_board}_bases_selftest)
  set(_stgen ${CMAKE_BINARY_DIR}/generated/bases_selftest)
  hinf_config_header(board ${_other} DIR ${_stgen} SUFFIX _bases_selftest)  # firmware/CMakeLists.txt
  add_library(${_st}_check OBJECT EXCLUDE_FROM_ALL src/bases_check.cpp)
  target_include_directories(${_st}_check BEFORE PRIVATE ${_stgen})
  target_link_libraries(${_st}_check PRIVATE hinf_fw_app_${_default_board})
  add_dependencies(${_st}_check hinf_board_header_bases_selftest)
  get_target_property(_srcs hinf_${_default_board} SOURCES)
  list(FILTER _srcs EXCLUDE REGEX "TARGET_OBJECTS")
  add_executable(${_st} EXCLUDE_FROM_ALL ${_srcs} $<TARGET_OBJECTS:${_st}_check>)
  foreach(_p INCLUDE_DIRECTORIES LINK_LIBRARIES LINK_OPTIONS)
    get_target_property(_v hinf_${_default_board} ${_p})
    list(FILTER _v EXCLUDE REGEX "-Map=")  # (the real image's map file stays its own)
    set_target_properties(${_st} PROPERTIES ${_p} "${_v}")
  endforeach()
  set_target_properties(${_st} PROPERTIES SUFFIX .elf LINK_DEPENDS ${HINF_STM32_LD})
  add_test(NAME stm32.bases_check_selftest COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target ${_st})
  set_tests_properties(stm32.bases_check_selftest PROPERTIES LABELS target TIMEOUT 120
                       PASS_REGULAR_EXPRESSION "undefined reference to `void hinf::pu::bases_token<\\(hinf::pu::BasesLayer\\)0")
endif()

# Static image checks (no board needed): vector table placement and entries, ISR in CCM SRAM.
find_program(HINF_ARM_OBJDUMP arm-none-eabi-objdump)
if(HINF_ARM_OBJDUMP)
  foreach(_i IN LISTS _images)
    string(REPLACE "hinf_" "" _n ${_i})
    add_test(NAME stm32.image.${_n}
      COMMAND ${HINF_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/image_check.py --objdump ${HINF_ARM_OBJDUMP}
              --nm ${HINF_ARM_NM} --elf $<TARGET_FILE:${_i}>)
    set_tests_properties(stm32.image.${_n} PROPERTIES LABELS target)
  endforeach()
  # the QEMU test image (hinf_target_tests, tests/target, added after hal/) has its vectors at 0
  # and no CCM: the check must reject it
  add_test(NAME stm32.image_selftest
    COMMAND ${HINF_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/image_check.py --objdump ${HINF_ARM_OBJDUMP}
            --nm ${HINF_ARM_NM} --elf $<TARGET_FILE:hinf_target_tests>)
  set_tests_properties(stm32.image_selftest PROPERTIES LABELS target
                       PASS_REGULAR_EXPRESSION "FAILED:.*isr_vector at 0x0, expected 0x08000000")
endif()

# The images' own __udivmoddi4 (src/udivmoddi4.cpp) checked on an emulated Cortex-M4: the QEMU
# test image start-up of tests/target plus test/udivmoddi4_check.cpp (exact q d + r = n, r < d on
# edge, per-bit-length and random operands, also through the '/' and '%' operators).
#   stm32.udivmoddi4            every division exact                         (label target)
#   stm32.udivmoddi4_selftest   a wrong quotient is reported (exit 1)        (label target)
find_program(HINF_QEMU_ARM qemu-system-arm)
set(_tt ${PROJECT_SOURCE_DIR}/tests/target)
if(HINF_QEMU_ARM)
  add_executable(hinf_udivmoddi4_check test/udivmoddi4_check.cpp src/udivmoddi4.cpp
                 ${_tt}/startup.cpp ${_tt}/semihosting.cpp ${_tt}/golden_check.cpp)
  set_target_properties(hinf_udivmoddi4_check PROPERTIES SUFFIX .elf LINK_DEPENDS ${_tt}/mps2_an386.ld)
  target_include_directories(hinf_udivmoddi4_check PRIVATE ${_tt})
  target_link_libraries(hinf_udivmoddi4_check PRIVATE hinf_fw hinf_cpu_cm4 hinf_firmware_options)
  target_link_options(hinf_udivmoddi4_check PRIVATE -T${_tt}/mps2_an386.ld -nostartfiles --specs=nano.specs)
  set(_qemu_args -M mps2-an386 -nographic -monitor none -semihosting-config enable=on,target=native)
  add_test(NAME stm32.udivmoddi4 COMMAND ${HINF_QEMU_ARM} ${_qemu_args} -kernel $<TARGET_FILE:hinf_udivmoddi4_check>)
  set_tests_properties(stm32.udivmoddi4 PROPERTIES LABELS target TIMEOUT 120
                       PASS_REGULAR_EXPRESSION "UDIVMODDI4 OK" FAIL_REGULAR_EXPRESSION "MISMATCH")
  add_test(NAME stm32.udivmoddi4_selftest
    COMMAND ${CMAKE_COMMAND} -DQEMU=${HINF_QEMU_ARM} "-DARGS=${_qemu_args}"
            -DIMAGE=$<TARGET_FILE:hinf_udivmoddi4_check> -DMODE=selftest -DEXPECT_RC=1
            "-DEXPECT_OUTPUT=MISMATCH __udivmoddi4 n=" -P ${_tt}/run_qemu.cmake)
  set_tests_properties(stm32.udivmoddi4_selftest PROPERTIES LABELS target TIMEOUT 120)
endif()
