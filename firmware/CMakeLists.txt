# The firmware: the fixed-rate cycle, state machine, drives on CAN, telemetry
# log, the pre-flight checks (bus budget) and the replay. May use control/
# and hal/ only (tools/check_layering.py).
file(GLOB CDPR_FIRMWARE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(cdpr_firmware STATIC ${CDPR_FIRMWARE_SOURCES})
target_link_libraries(cdpr_firmware PUBLIC cdpr_control cdpr_hal Threads::Threads)
