# Double-precision reference of the robust law family (host only): ref_law.{h,cpp}, and `hil_ref`,
# the `hil` runner with that reference linked in place of firmware/control/robust_law.cpp
# (robust_law_ref.cpp defines the same law API; the rest is the real firmware application).
add_library(hinf_ref_law STATIC ref_law.cpp)
target_include_directories(hinf_ref_law PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hinf_ref_law PRIVATE hinf_host_options)

add_executable(hil_ref robust_law_ref.cpp ${PROJECT_SOURCE_DIR}/host_sim/app/hil_main.cpp)
# robust_law_ref.cpp comes first on the link line as an object: the control library's
# robust_law.cpp member is then never needed (every symbol it defines is already defined).
target_link_libraries(hil_ref PRIVATE hinf_ref_law hinf_sim hinf_stream_bridge hinf_fw_app hinf_host_options)
# Its default table: config/designs/robust_adapt.toml through the gain tool (not a firmware table).
set(_ref_dir ${CMAKE_BINARY_DIR}/generated/ref_tables)
set(_ref_toml ${PROJECT_SOURCE_DIR}/config/designs/robust_adapt.toml)
add_custom_command(
  OUTPUT ${_ref_dir}/robust_adapt_gains.csv ${_ref_dir}/robust_adapt_report.md
  COMMAND ${HINF_GAINS_EXE} ${_ref_toml} --out-dir ${_ref_dir} --quiet
  DEPENDS ${_ref_toml} ${PROJECT_SOURCE_DIR}/config/motors/table1_L3m59.toml ${HINF_GAINS_DEPS}
  COMMENT "hinf_gains: config/designs/robust_adapt.toml -> generated/ref_tables (hil_ref's default)"
  VERBATIM)
add_custom_target(hinf_ref_tables DEPENDS ${_ref_dir}/robust_adapt_gains.csv)
target_compile_definitions(hil_ref PRIVATE
  HINF_PYTHON_PATH="${HINF_PYTHON}"
  HINF_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  HINF_REF_DEFAULT_TABLE="${_ref_dir}/robust_adapt_gains.csv")
add_dependencies(hil_ref hinf_gain_tables hinf_ref_tables)
