# The firmware: the fixed-rate cycle, state machine, drives on CAN, telemetry log (winchctl).
file(GLOB CDPR_FIRMWARE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER CDPR_FIRMWARE_SOURCES EXCLUDE REGEX ".*/(winchctl_main|sim_run)\\.cpp$")
add_library(cdpr_firmware STATIC ${CDPR_FIRMWARE_SOURCES})
target_link_libraries(cdpr_firmware PUBLIC cdpr_control cdpr_hal cdpr_loader Threads::Threads)

# The in-process simulation of firmware + rig over VirtualBus (winchctl --sim).
add_library(cdpr_firmware_sim STATIC sim_run.cpp)
target_link_libraries(cdpr_firmware_sim PUBLIC cdpr_firmware cdpr_sim)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/winchctl_main.cpp)
  add_executable(winchctl winchctl_main.cpp)
  target_link_libraries(winchctl PRIVATE cdpr_firmware_sim CLI11::CLI11)
  target_compile_definitions(winchctl PRIVATE CDPR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
