# The hardware boundary. hal/include/hal/ is the contract (header only, same for every back end);
# the back end is chosen by the build: hal/host in the host preset, hal/stm32g4 in cm4.
add_library(hinf_hal_contract INTERFACE)
target_include_directories(hinf_hal_contract INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)

if(HINF_TARGET STREQUAL "host")
  add_subdirectory(host)
else()
  add_subdirectory(stm32g4)
endif()
