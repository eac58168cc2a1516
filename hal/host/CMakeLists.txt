# Host back end of the HAL: the contract's functions on emulated registers (registers.h).
# The emulator (host_sim) links it and drives the registers lock-step.
# The NV storage back end (nv_host.cpp, hal/nv.h) is its own library, so the unit tests' and
# fuzzers' fake HALs link it too.
add_library(hinf_hal_host_nv STATIC nv_host.cpp)
target_include_directories(hinf_hal_host_nv PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hinf_hal_host_nv PUBLIC hinf_hal_contract PRIVATE hinf_host_options)
add_library(hinf_hal_host STATIC hal_host.cpp)
target_include_directories(hinf_hal_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hinf_hal_host PUBLIC hinf_hal_contract hinf_hal_host_nv PRIVATE hinf_host_options)
