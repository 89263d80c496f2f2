# Hardware abstraction: CAN frames and buses (SocketCAN, virtual), clocks,
# the ODrive CANSimple codec (pure), the CAN settings and the winch drives in
# the drive's own units. Uses no other module (tools/check_layering.py).
file(GLOB CDPR_HAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(cdpr_hal STATIC ${CDPR_HAL_SOURCES})
target_include_directories(cdpr_hal PUBLIC ${PROJECT_SOURCE_DIR})

# The firmware's version (hal/version.hpp), from git at every build.
set(CDPR_VERSION_CPP ${CMAKE_CURRENT_BINARY_DIR}/generated/version.cpp)
add_custom_target(cdpr_version
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${CDPR_VERSION_CPP} -DVERSION=${PROJECT_VERSION}
          -P ${PROJECT_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${CDPR_VERSION_CPP}
  COMMENT "firmware version from git"
  VERBATIM)
target_sources(cdpr_hal PRIVATE ${CDPR_VERSION_CPP})
add_dependencies(cdpr_hal cdpr_version)
