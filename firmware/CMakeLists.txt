# The firmware core: freestanding C++17, integer fixed point, no vendor header, no #ifdef for
# the target. Built natively in the host preset (so tests and the emulator run this very code)
# and cross-compiled in the cm4 preset.

# Core sources: fixed-point arithmetic and FOC transforms (no HAL, no state).
set(HINF_FW_CORE_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/fixed/angle.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/foc/transforms.cpp
)

# hinf_add_firmware_library(<name> <cpu-options-target or "">)
function(hinf_add_firmware_library name cpu)
  add_library(${name} STATIC ${HINF_FW_CORE_SOURCES})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_FUNCTION_LIST_DIR})
  target_link_libraries(${name} PRIVATE hinf_firmware_options)
  if(cpu)
    target_link_libraries(${name} PUBLIC ${cpu})
  endif()
endfunction()

if(HINF_TARGET STREQUAL "host")
  hinf_add_firmware_library(hinf_fw "")
else()
  hinf_add_firmware_library(hinf_fw hinf_cpu_cm4)

  # The no-floating-point check: the same sources for a Cortex-M0+ with the soft-float ABI.
  # Any floating-point operation at run time would reference an __aeabi_f*/__aeabi_d* helper
  # (or a conversion __aeabi_*2*): the build fails naming the symbol and the object.
  hinf_add_firmware_library(hinf_fw_m0plus hinf_cpu_cm0plus)
  add_custom_command(TARGET hinf_fw_m0plus POST_BUILD
    COMMAND ${CMAKE_COMMAND} -DNM=${HINF_ARM_NM} -DLIB=$<TARGET_FILE:hinf_fw_m0plus>
            -P ${PROJECT_SOURCE_DIR}/cmake/CheckNoFloat.cmake
    COMMENT "Checking the firmware core references no floating-point helper (Cortex-M0+, soft float)"
    VERBATIM)
  add_test(NAME firmware.no_float_helpers
    COMMAND ${CMAKE_COMMAND} -DNM=${HINF_ARM_NM} -DLIB=$<TARGET_FILE:hinf_fw_m0plus>
            -P ${PROJECT_SOURCE_DIR}/cmake/CheckNoFloat.cmake)
  set_tests_properties(firmware.no_float_helpers PROPERTIES LABELS target)
endif()

# --- board constants (config/boards) ---
# The board file is the one source of truth for scaling (shunt, amplifier, ADC, bus divider,
# dead time, limits). `hinf_config header board` (tools/config) turns it into
# generated/board/board_config.h (#include "board/board_config.h"); the emulator reads the same
# file with the same loader and checks it against it.
set(HINF_BOARD "${PROJECT_SOURCE_DIR}/config/boards/nucleo_g431rb_ihm07m1.toml"
    CACHE FILEPATH "Board file (config/boards/*.toml) compiled into the firmware")
# The generator `hinf_config`: a target of the host tree; in the cross build, tools/config built
# for the host with ExternalProject_Add (a standalone CMake project too, small: the firmware
# waits for it, not for the gain tool), or an already built one (HINF_CONFIG_TOOL: the test
# command passes the host build's).
set(HINF_CONFIG_TOOL "" CACHE FILEPATH "Prebuilt hinf_config executable for the cross build's headers (empty: build it)")
if(HINF_CONFIG_TOOL AND NOT EXISTS ${HINF_CONFIG_TOOL})
  message(FATAL_ERROR "HINF_CONFIG_TOOL=${HINF_CONFIG_TOOL} does not exist (build the host preset's hinf_config first)")
endif()
if(NOT HINF_TARGET STREQUAL "host" AND NOT HINF_CONFIG_TOOL)
  include(ExternalProject)
  ExternalProject_Add(hinf_config_host
    SOURCE_DIR ${PROJECT_SOURCE_DIR}/tools/config
    BINARY_DIR ${CMAKE_BINARY_DIR}/hinf_config_host
    CMAKE_ARGS -DCMAKE_BUILD_TYPE=Release
    INSTALL_COMMAND ""
    BUILD_ALWAYS ON
    BUILD_BYPRODUCTS ${CMAKE_BINARY_DIR}/hinf_config_host/hinf_config)
endif()
# hinf_config_header(<kind> <toml file> [DIR <dir>] [SUFFIX <s>]): `hinf_config header <kind>`
# turns the file into <dir>/<kind>/<kind>_config.h (default dir: generated/); interface target
# hinf_<kind>_config<s> carries the include dir and the dependency on the custom target
# hinf_<kind>_header<s>. Used for the board and the motor (and for each board of hal/stm32g4).
function(hinf_config_header kind toml)
  cmake_parse_arguments(arg "" "DIR;SUFFIX" "" ${ARGN})
  if(NOT arg_DIR)
    set(arg_DIR ${CMAKE_BINARY_DIR}/generated)
  endif()
  if(HINF_TARGET STREQUAL "host")
    set(tool $<TARGET_FILE:hinf_config>)
    set(deps hinf_config)
  elseif(HINF_CONFIG_TOOL)
    set(tool ${HINF_CONFIG_TOOL})
    set(deps ${HINF_CONFIG_TOOL})
  else()
    set(tool ${CMAKE_BINARY_DIR}/hinf_config_host/hinf_config)
    set(deps hinf_config_host ${tool})
  endif()
  set(header ${arg_DIR}/${kind}/${kind}_config.h)
  add_custom_command(OUTPUT ${header}
    COMMAND ${tool} header ${kind} ${toml} ${header}
    DEPENDS ${toml} ${deps}
    COMMENT "${kind} constants from ${toml}" VERBATIM)
  add_custom_target(hinf_${kind}_header${arg_SUFFIX} DEPENDS ${header})
  add_library(hinf_${kind}_config${arg_SUFFIX} INTERFACE)
  target_include_directories(hinf_${kind}_config${arg_SUFFIX} BEFORE INTERFACE ${arg_DIR})
  add_dependencies(hinf_${kind}_config${arg_SUFFIX} hinf_${kind}_header${arg_SUFFIX})
endfunction()
hinf_config_header(board ${HINF_BOARD})

# hinf_image_config(<dir> <designs>): <dir>/image/image_config.h, the control designs an image
# carries (drive/image.h: one constexpr flag per design), and <dir>/image/image_tables.h, their
# gain tables (the generated headers of those designs only, and one pointer per shipped table,
# nullptr for a design left out: drive/tables_check.cpp, drive/laws.h). A design left out costs
# the image none of its code or tables (its branches are `if constexpr`), needs no table of its
# own (none is generated for it) and is refused by `design`. The host, the emulator and the QEMU
# replay carry every design (generated/image/); each STM32 board image its own list
# (hal/stm32g4/boards/<board>/board.cmake HINF_IMAGE_DESIGNS).
set(HINF_ALL_DESIGNS pi paper robust robust_adapt CACHE INTERNAL "the control designs (drive/image.h)")
set(HINF_ALL_DESIGN_FLAGS kPi kPaper kRobust kRobustAdapt CACHE INTERNAL "their flags in image/image_config.h (paper: also paper_without_hinf)")
# the symbols of each design's law and table (an image's size check: hal/stm32g4 size_check.py --absent)
set(HINF_ALL_DESIGN_SYMBOLS "PiLaw::step" "PaperLaw|paper_20k" "RobustLaw::step|tables::robust::" "AdaptLaw|tables::robust_adapt::"
    CACHE INTERNAL "per design, a regular expression of its law's and table's symbols")
# per design, the gain tables (config/designs/<table>.toml) its code includes ("-": none; paper:
# control/paper_designs.h names paper_fast beside paper_20k) and its control library source
set(HINF_ALL_DESIGN_TABLES "-" "paper_20k,paper_fast" "robust" "robust_adapt" CACHE INTERNAL "per design, its gain tables")
set(HINF_ALL_DESIGN_CONTROL_SOURCES "-" "control/paper_law.cpp" "control/robust_law.cpp" "control/adapt_law.cpp"
    CACHE INTERNAL "per design, its control law's source (firmware/)")
# hinf_design_tables(<out> <designs>): the gain tables of those designs
function(hinf_design_tables out designs)
  set(_r "")
  foreach(_d _t IN ZIP_LISTS HINF_ALL_DESIGNS HINF_ALL_DESIGN_TABLES)
    if(_d IN_LIST designs AND NOT _t STREQUAL "-")
      string(REPLACE "," ";" _t "${_t}")
      list(APPEND _r ${_t})
    endif()
  endforeach()
  set(${out} ${_r} PARENT_SCOPE)
endfunction()
function(hinf_image_config dir designs)
  foreach(_d IN LISTS designs)
    if(NOT _d IN_LIST HINF_ALL_DESIGNS)
      message(FATAL_ERROR "image designs: unknown design '${_d}' (known: ${HINF_ALL_DESIGNS})")
    endif()
  endforeach()
  if(designs STREQUAL "")
    message(FATAL_ERROR "image designs: an image needs at least one design (known: ${HINF_ALL_DESIGNS})")
  endif()
  set(_flags "")
  foreach(_d _name IN ZIP_LISTS HINF_ALL_DESIGNS HINF_ALL_DESIGN_FLAGS)
    if(_d IN_LIST designs)
      set(_v true)
    else()
      set(_v false)
    endif()
    string(APPEND _flags "inline constexpr bool ${_name} = ${_v};\n")
  endforeach()
  list(JOIN designs ", " _list)
  string(APPEND _flags "inline constexpr const char* kDesignList = \"${_list}\";  // for messages\n")
  file(CONFIGURE OUTPUT ${dir}/image/image_config.h CONTENT
"// Generated by CMake (firmware/CMakeLists.txt hinf_image_config): the designs this image carries.
#pragma once
namespace hinf::image {
${_flags}}  // namespace hinf::image
")
  hinf_design_tables(_tables "${designs}")
  set(_includes "#include \"control/gain_table.h\"\n")
  if("paper" IN_LIST designs)
    string(APPEND _includes "#include \"control/paper_designs.h\"  // the paper design's tables and their layouts\n")
  endif()
  foreach(_t IN LISTS _tables)
    string(APPEND _includes "#include \"tables/${_t}_gains.h\"\n")
  endforeach()
  # the shipped tables (drive/tables_check.h ShippedTable) and their pointers
  set(_shipped paper_20k robust robust_adapt)
  set(_names kPaper20kTable kRobustTable kRobustAdaptTable)
  set(_ptrs "")
  foreach(_t _name IN ZIP_LISTS _shipped _names)
    if(_t IN_LIST _tables)
      string(APPEND _ptrs "inline constexpr const ctl::GainTable* ${_name} = &tables::${_t}::kTable;\n")
    else()
      string(APPEND _ptrs "inline constexpr const ctl::GainTable* ${_name} = nullptr;  // design not in this image\n")
    endif()
  endforeach()
  if("paper" IN_LIST designs)
    string(APPEND _ptrs "inline constexpr const ctl::PaperLayout* kPaper20kLayout = &ctl::kPaper20kLayout;\n"
                        "inline constexpr int kPaper20kGridShift = tables::paper_20k::kGridShift;\n")
  else()
    string(APPEND _ptrs "inline constexpr const ctl::PaperLayout* kPaper20kLayout = nullptr;  // design not in this image\n"
                        "inline constexpr int kPaper20kGridShift = 0;  // (not read: design not in this image)\n")
  endif()
  file(CONFIGURE OUTPUT ${dir}/image/image_tables.h CONTENT
"// Generated by CMake (firmware/CMakeLists.txt hinf_image_config): the gain tables of this image's
// designs (only theirs are generated for it); nullptr where the image leaves the design out.
#pragma once
${_includes}#include \"control/paper_law.h\"
namespace hinf::image {
${_ptrs}}  // namespace hinf::image
")
endfunction()
# The designs of the default libraries (hinf_fw_control, hinf_fw_app and their M0+ copies:
# generated/image/, generated/tables/ at HINF_BOARD's bases): every design for the host, the
# emulator and the QEMU replay; the board presets name their image's, so that no table of a design
# the board's images leave out is made at the board's bases (the gain tool may refuse its motor).
set(HINF_FW_DESIGNS "${HINF_ALL_DESIGNS}" CACHE STRING "Designs of the default firmware libraries (every design unless a board preset names fewer)")
if(HINF_TARGET STREQUAL "host" AND NOT HINF_FW_DESIGNS STREQUAL "${HINF_ALL_DESIGNS}")
  message(FATAL_ERROR "HINF_FW_DESIGNS='${HINF_FW_DESIGNS}': the host build (emulator, tests) carries every design (${HINF_ALL_DESIGNS})")
endif()
hinf_image_config(${CMAKE_BINARY_DIR}/generated "${HINF_FW_DESIGNS}")
foreach(_lib hinf_fw hinf_fw_m0plus)
  if(TARGET ${_lib})
    target_link_libraries(${_lib} PUBLIC hinf_board_config)
    add_dependencies(${_lib} hinf_board_header)
  endif()
endforeach()
# --- end board constants ---

# --- motor constants (config/motors) ---
# The motor file is the one source of truth for the nominal motor (R, L, phi, p, F, J, KT):
# `hinf_config header motor` turns it into generated/motor/motor_config.h (#include
# "motor/motor_config.h"), used by the feedforward and the control laws; the emulator and the
# gain tool read the same file with the same loader. The sensorless designs' tables are made for
# it too (HINF_MOTOR_TABLES below): a motor of one's own is one cache variable, no file to edit.
set(HINF_MOTOR "${PROJECT_SOURCE_DIR}/config/motors/table1_L3m59.toml"
    CACHE FILEPATH "Motor file (config/motors/*.toml) compiled into the firmware")
hinf_config_header(motor ${HINF_MOTOR})
# --- end motor constants ---

# --- gain tables (tools/hinf_gains) ---
# The firmware's gain tables are GENERATED from config/designs/<design>.toml by tools/hinf_gains
# into ${CMAKE_BINARY_DIR}/generated/tables/ whenever the design file, the motor file it names,
# or the tool changes; no hand-edited table can drift from its design. The control laws need
# them (control/robust_law.cpp, drive/tables_check.cpp, drive/laws.h): a missing design file
# stops the configuration. Host build: the tool is a target of this tree. Cross build: the tool
# is built for the host with ExternalProject_Add (tools/hinf_gains is a standalone CMake project).
set(HINF_TABLES_DIR ${CMAKE_BINARY_DIR}/generated/tables)
# HINF_GAIN_TOOL: an already built hinf_gains (the fuzz preset uses the host build's, so the
# clang/sanitizer tree does not compile the Eigen tool again; the test command passes it to the
# cross build too). Empty: build the tool here.
set(HINF_GAIN_TOOL "" CACHE FILEPATH "Prebuilt hinf_gains executable for the gain tables (empty: build it)")
if(HINF_GAIN_TOOL)
  if(NOT EXISTS ${HINF_GAIN_TOOL})
    message(FATAL_ERROR "HINF_GAIN_TOOL=${HINF_GAIN_TOOL} does not exist (the fuzz preset needs the host build's "
                        "tool first: cmake --preset host && cmake --build --preset host --target hinf_gains)")
  endif()
  set(_hg_tool ${HINF_GAIN_TOOL})
  set(_hg_deps ${HINF_GAIN_TOOL})
elseif(HINF_TARGET STREQUAL "host")
  set(_hg_tool $<TARGET_FILE:hinf_gains>)
  set(_hg_deps hinf_gains)
else()
  include(ExternalProject)
  set(_hg_bin ${CMAKE_BINARY_DIR}/hinf_gains_host)
  ExternalProject_Add(hinf_gains_host
    SOURCE_DIR ${PROJECT_SOURCE_DIR}/tools/hinf_gains
    BINARY_DIR ${_hg_bin}
    CMAKE_ARGS -DCMAKE_BUILD_TYPE=Release
    INSTALL_COMMAND ""
    BUILD_ALWAYS ON
    BUILD_BYPRODUCTS ${_hg_bin}/hinf_gains)
  set(_hg_tool ${_hg_bin}/hinf_gains)
  set(_hg_deps hinf_gains_host ${_hg_bin}/hinf_gains)
endif()
# The gain tool every later folder runs (tests/ref_law's reference tables, the config tests, the
# board images' tables: hinf_gain_tables below).
set(HINF_GAINS_EXE ${_hg_tool} CACHE INTERNAL "the gain tool")
set(HINF_GAINS_DEPS ${_hg_deps} CACHE INTERNAL "the gain tool's dependencies")
# The tables made for the compiled-in motor HINF_MOTOR, whatever motor their design file names
# (the laws that run them take its constants from motor/motor_config.h); the paper's tables keep
# the paper's motor.
set(HINF_MOTOR_TABLES robust robust_adapt CACHE INTERNAL "gain tables made for HINF_MOTOR")
# hinf_gain_tables(<target> <dir> <board file> <table>...): custom target <target> generating
# <dir>/<table>_gains.h (.csv, .bin, _report.md) from config/designs/<table>.toml at the per-unit
# bases of <board file>, for HINF_MOTOR if the table is in HINF_MOTOR_TABLES (the tool refuses a
# motor that does not fit the bases or the laws' fixed-point paths, naming the parameter).
function(hinf_gain_tables target dir board)
  set(_outputs "")
  foreach(_design IN LISTS ARGN)
    set(_toml ${PROJECT_SOURCE_DIR}/config/designs/${_design}.toml)
    if(NOT EXISTS ${_toml})
      message(FATAL_ERROR "gain tables: design file ${_toml} is missing (table '${_design}' is required by the firmware or its tests)")
    endif()
    file(STRINGS ${_toml} _mline REGEX "^motor *= *\"")
    if(NOT _mline)
      message(FATAL_ERROR "gain tables: ${_toml} names no motor file (expected a line: motor = \"<file>\")")
    endif()
    string(REGEX REPLACE "^motor *= *\"([^\"]+)\".*" "\\1" _motor "${_mline}")
    get_filename_component(_motor ${_motor} ABSOLUTE BASE_DIR ${PROJECT_SOURCE_DIR}/config/designs)
    set(_motor_arg "")
    if(_design IN_LIST HINF_MOTOR_TABLES)
      set(_motor ${HINF_MOTOR})
      set(_motor_arg --motor ${HINF_MOTOR})
    endif()
    file(RELATIVE_PATH _rel ${CMAKE_BINARY_DIR} ${dir}/${_design}_gains.h)
    get_filename_component(_board_name ${board} NAME_WE)
    add_custom_command(
      OUTPUT ${dir}/${_design}_gains.h ${dir}/${_design}_gains.csv ${dir}/${_design}_report.md
      COMMAND ${HINF_GAINS_EXE} ${_toml} ${_motor_arg} --out-dir ${dir} --board ${board} --quiet
      DEPENDS ${_toml} ${_motor} ${board} ${HINF_GAINS_DEPS}
      COMMENT "hinf_gains: config/designs/${_design}.toml -> ${_rel} (bases of ${_board_name})"
      VERBATIM)
    list(APPEND _outputs ${dir}/${_design}_gains.h)
  endforeach()
  add_custom_target(${target} DEPENDS ${_outputs})
endfunction()
# the default libraries' tables at the default board's bases (with every design also the printed
# `paper` table of the tests)
if(HINF_FW_DESIGNS STREQUAL "${HINF_ALL_DESIGNS}")
  set(_fw_tables paper paper_20k paper_fast robust robust_adapt)
else()
  hinf_design_tables(_fw_tables "${HINF_FW_DESIGNS}")
endif()
hinf_gain_tables(hinf_gain_tables ${HINF_TABLES_DIR} ${HINF_BOARD} ${_fw_tables})

# hinf_fw_tables: the generated headers (tables/<design>_gains.h) for the tests that read a
# table directly; the firmware's own table check is drive/tables_check.cpp (hinf_fw_app).
add_library(hinf_fw_tables INTERFACE)
add_dependencies(hinf_fw_tables hinf_gain_tables)
target_include_directories(hinf_fw_tables INTERFACE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(hinf_fw_tables INTERFACE hinf_fw_app)
# --- end gain tables ---


# --- control laws, drive and application (firmware/control, firmware/drive, firmware/app) ---
# hinf_fw_control: reference generator, gain tables (format, interpolation, the shipped tables'
# check), the control laws; no HAL, no state of its own. hinf_fw_app: the drive's per-period
# pipeline (firmware/drive, hardware-free) and the application behind the HAL contract (ISR glue,
# main loop, command front ends); it provides hinf::app::{init,isr_adc_eoc,background}. In the
# cm4 build both are also compiled for the Cortex-M0+ (soft float) and checked for floating-point
# helpers. Every source is listed: a missing one fails the configuration.
# --- framed protocol (firmware/proto: COBS, CRC-16/CCITT-FALSE, frame decoder; README there) ---
# hinf_fw_proto: no HAL, no state outside its objects; also built for the Cortex-M0+ and checked
# for floating-point helpers in the cm4 build.
function(hinf_add_proto_library suffix cpu)
  add_library(hinf_fw_proto${suffix} STATIC ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/proto/proto.cpp)
  target_include_directories(hinf_fw_proto${suffix} PUBLIC ${CMAKE_CURRENT_FUNCTION_LIST_DIR})
  target_link_libraries(hinf_fw_proto${suffix} PRIVATE hinf_firmware_options)
  if(cpu)
    target_link_libraries(hinf_fw_proto${suffix} PUBLIC ${cpu})
  endif()
endfunction()
if(HINF_TARGET STREQUAL "host")
  hinf_add_proto_library("" "")
else()
  hinf_add_proto_library("" hinf_cpu_cm4)
  hinf_add_proto_library("_m0plus" hinf_cpu_cm0plus)
endif()
# --- end framed protocol ---
# (the control laws of the designs, HINF_ALL_DESIGN_CONTROL_SOURCES, join these per library; the
# link-time token of the per-unit bases, control/bases.cpp and drive/bases.cpp: units/per_unit.h)
set(HINF_FW_CONTROL_SOURCES
  control/bases.cpp
  control/gain_interp.cpp
  control/gain_table.cpp
  control/reference.cpp
  control/reference_plan.cpp
  util/crc32.cpp
)
set(HINF_FW_APP_SOURCES
  drive/bases.cpp
  drive/tables_check.cpp  # (with the application: only the image's designs' tables, drive/image.h)
  fixed/bfp.cpp
  drive/ident.cpp
  drive/adapt_stage.cpp
  drive/laws.cpp
  drive/setpoint.cpp
  drive/state.cpp
  app/app.cpp
  app/main_loop.cpp
  app/commands.cpp
  app/decimal.cpp
  app/executor.cpp
  app/frames.cpp
  app/info.cpp
  app/params.cpp
  app/identify.cpp
  app/protect.cpp
  app/record_store.cpp
  app/sync.cpp
)
# Build identification for `info` (app/info.cpp): version, git hash, build date, regenerated at
# every build and rewritten only when it changes (cmake/BuildInfo.cmake).
set(_build_info_dir ${CMAKE_BINARY_DIR}/generated_build_info)
add_custom_target(hinf_build_info_header
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${_build_info_dir}/build_info/build_info.h
          -DVERSION=${PROJECT_VERSION} -P ${PROJECT_SOURCE_DIR}/cmake/BuildInfo.cmake
  BYPRODUCTS ${_build_info_dir}/build_info/build_info.h
  COMMENT "Build identification (git hash, date)" VERBATIM)
add_library(hinf_build_info INTERFACE)
target_include_directories(hinf_build_info INTERFACE ${_build_info_dir})
add_dependencies(hinf_build_info hinf_build_info_header)
# Test-only console commands (fault injection: app/test_commands.h) exist in host and test builds
# only; the target image links the empty table.
if(HINF_TARGET STREQUAL "host")
  option(HINF_TEST_COMMANDS "Link the test-only console commands (inject ...) into the firmware app" ON)
else()
  option(HINF_TEST_COMMANDS "Link the test-only console commands (inject ...) into the firmware app" OFF)
endif()
if(HINF_TEST_COMMANDS)
  list(APPEND HINF_FW_APP_SOURCES app/test_commands.cpp)
else()
  list(APPEND HINF_FW_APP_SOURCES app/test_commands_off.cpp)
endif()
list(TRANSFORM HINF_FW_CONTROL_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
list(TRANSFORM HINF_FW_APP_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
set(HINF_FW_CONTROL_SOURCES ${HINF_FW_CONTROL_SOURCES} CACHE INTERNAL "the control library's sources without the laws")
set(HINF_FW_APP_SOURCES ${HINF_FW_APP_SOURCES} CACHE INTERNAL "the application library's sources")
# hinf_add_control_libraries(<suffix> <core> <cpu> [PROTO <target>] [BOARD <board file>]
#                            [BOARD_CONFIG <target>] [DIR <dir>] [DESIGNS <design>...]):
# hinf_fw_control<suffix> (the laws of the designs named) and hinf_fw_app<suffix>, compiled
# against the board constants of BOARD_CONFIG, so every per-unit base (units/per_unit.h: the laws,
# the feedforward, the drive) is that board's. Default: the default board (HINF_BOARD,
# hinf_board_config) with HINF_FW_DESIGNS and the tables in generated/. With DIR: the image's own
# <dir>/image/ (hinf_image_config) and <dir>/tables/, only the designs' tables, made at BOARD's
# bases, first on both libraries' include paths (hal/stm32g4: one call per board image).
function(hinf_add_control_libraries suffix core cpu)
  cmake_parse_arguments(arg "" "PROTO;BOARD;BOARD_CONFIG;DIR" "DESIGNS" ${ARGN})
  if(NOT arg_PROTO)
    set(arg_PROTO hinf_fw_proto${suffix})
  endif()
  if(NOT arg_BOARD_CONFIG)
    set(arg_BOARD_CONFIG hinf_board_config)
  endif()
  if(NOT arg_DESIGNS)
    set(arg_DESIGNS ${HINF_FW_DESIGNS})
  endif()
  set(_control ${HINF_FW_CONTROL_SOURCES})
  foreach(_d _src IN ZIP_LISTS HINF_ALL_DESIGNS HINF_ALL_DESIGN_CONTROL_SOURCES)
    if(_d IN_LIST arg_DESIGNS AND NOT _src STREQUAL "-")
      list(APPEND _control ${PROJECT_SOURCE_DIR}/firmware/${_src})
    endif()
  endforeach()
  if(arg_DIR)
    hinf_image_config(${arg_DIR} "${arg_DESIGNS}")
    hinf_design_tables(_tables "${arg_DESIGNS}")
    hinf_gain_tables(hinf_gain_tables${suffix} ${arg_DIR}/tables ${arg_BOARD} ${_tables})
    set(_tables_target hinf_gain_tables${suffix})
  else()
    set(_tables_target hinf_gain_tables)
  endif()
  add_library(hinf_fw_control${suffix} STATIC ${_control})
  target_include_directories(hinf_fw_control${suffix} PUBLIC ${PROJECT_SOURCE_DIR}/firmware)
  target_link_libraries(hinf_fw_control${suffix} PUBLIC ${core} hinf_motor_config ${arg_BOARD_CONFIG} PRIVATE hinf_firmware_options)
  add_dependencies(hinf_fw_control${suffix} ${_tables_target})  # control/*.cpp include generated/tables/*_gains.h
  add_library(hinf_fw_app${suffix} STATIC ${HINF_FW_APP_SOURCES})
  target_link_libraries(hinf_fw_app${suffix} PUBLIC hinf_fw_control${suffix} hinf_hal_contract ${arg_BOARD_CONFIG}
                        ${arg_PROTO} hinf_build_info PRIVATE hinf_firmware_options)
  add_dependencies(hinf_fw_app${suffix} ${_tables_target})  # drive/laws.h includes generated/tables/*_gains.h
  if(arg_DIR)
    # the image's own headers (its designs' tables and flags, its board's constants) before the
    # default ones (generated/, which hinf_fw and hinf_motor_config carry), on the libraries and
    # on what links them
    get_target_property(_board_dirs ${arg_BOARD_CONFIG} INTERFACE_INCLUDE_DIRECTORIES)
    foreach(_lib hinf_fw_control${suffix} hinf_fw_app${suffix})
      target_include_directories(${_lib} BEFORE PUBLIC ${arg_DIR} ${_board_dirs})
    endforeach()
  endif()
  if(cpu)
    target_link_libraries(hinf_fw_control${suffix} PUBLIC ${cpu})
  endif()
endfunction()
# Main-loop-only sources are optimised for size on the MCU (the image's code budget is 40 KiB;
# proto/proto.cpp: the ISR's telemetry latch is inline in app/frames.h and calls none of it);
# the ISR path keeps the build type's -O3 (its instruction count is gated, not its size).
if(NOT HINF_TARGET STREQUAL "host")
  # (the board images compile the app again in hal/stm32g4: the property is set there too)
  set(_main_loop_sources app/main_loop.cpp app/commands.cpp app/identify.cpp fixed/bfp.cpp drive/ident.cpp app/executor.cpp app/frames.cpp app/protect.cpp app/sync.cpp
                         app/decimal.cpp app/info.cpp app/params.cpp app/record_store.cpp
                         app/test_commands.cpp app/test_commands_off.cpp
                         control/gain_table.cpp control/reference_plan.cpp control/gain_interp.cpp drive/tables_check.cpp
                         drive/laws.cpp drive/state.cpp util/crc32.cpp proto/proto.cpp)
  list(TRANSFORM _main_loop_sources PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
  set_source_files_properties(${_main_loop_sources} PROPERTIES COMPILE_OPTIONS "-Os")
  # the ISR glue (app.cpp: the drive's period inlined, and the laws' out-of-line RUN step): -O2
  # (-O3's inlining and unrolling cost 1.5 KiB of code; the ISR count moves by < 25 instructions,
  # measured with isr_icount)
  set(HINF_FW_O2_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/app/app.cpp CACHE INTERNAL "")
  set_source_files_properties(${HINF_FW_O2_SOURCES} PROPERTIES COMPILE_OPTIONS "-O2")
  set(HINF_FW_MAIN_LOOP_SOURCES ${_main_loop_sources} CACHE INTERNAL "main-loop-only firmware sources (-Os on the MCU)")
endif()
if(HINF_TARGET STREQUAL "host")
  hinf_add_control_libraries("" hinf_fw "")
else()
  hinf_add_control_libraries("" hinf_fw hinf_cpu_cm4)
  hinf_add_control_libraries("_m0plus" hinf_fw_m0plus hinf_cpu_cm0plus)
  foreach(_lib hinf_fw_control_m0plus hinf_fw_app_m0plus hinf_fw_proto_m0plus)
    add_custom_command(TARGET ${_lib} POST_BUILD
      COMMAND ${CMAKE_COMMAND} -DNM=${HINF_ARM_NM} -DLIB=$<TARGET_FILE:${_lib}>
              -P ${PROJECT_SOURCE_DIR}/cmake/CheckNoFloat.cmake
      COMMENT "Checking ${_lib} references no floating-point helper (Cortex-M0+, soft float)"
      VERBATIM)
    add_test(NAME firmware.no_float_helpers.${_lib}
      COMMAND ${CMAKE_COMMAND} -DNM=${HINF_ARM_NM} -DLIB=$<TARGET_FILE:${_lib}>
              -P ${PROJECT_SOURCE_DIR}/cmake/CheckNoFloat.cmake)
    set_tests_properties(firmware.no_float_helpers.${_lib} PROPERTIES LABELS target)
  endforeach()
endif()
# --- end control laws, drive and application ---

# --- layer order (firmware/README.md "Layers"; tools/check_layers.py) ---
# Every include of a firmware source names a folder its layer may depend on: no upward include
# (control/foc/fixed/util/proto/units -> drive or app, drive -> app), nothing from the emulator
# or a HAL back end. The selftest shows the check fails: eight includes against the order are
# planted in tests/unit/layers_fixture (and one file of allowed includes is not reported).
if(HINF_PYTHON)
  add_test(NAME firmware.layers COMMAND ${HINF_PYTHON} ${PROJECT_SOURCE_DIR}/tools/check_layers.py ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(firmware.layers PROPERTIES LABELS unit)
  add_test(NAME firmware.layers_selftest
    COMMAND ${HINF_PYTHON} ${PROJECT_SOURCE_DIR}/tools/check_layers.py ${PROJECT_SOURCE_DIR}/tests/unit/layers_fixture)
  set_tests_properties(firmware.layers_selftest PROPERTIES LABELS unit
                       PASS_REGULAR_EXPRESSION "check_layers.py: 8 includes against the layer order")
else()
  message(WARNING "No Python 3 (HINF_PYTHON): the layer check firmware.layers is disabled")
endif()
# --- end layer order ---
