# Hardware abstraction: CAN frames and buses (SocketCAN, virtual), clocks,
# the ODrive CANSimple codec (pure), the CAN settings and the winch drives in
# the drive's own units. Uses no other module (tools/check_layering.py).
file(GLOB CDPR_HAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(cdpr_hal STATIC ${CDPR_HAL_SOURCES})
target_include_directories(cdpr_hal PUBLIC ${PROJECT_SOURCE_DIR})
