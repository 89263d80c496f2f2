# Simulated plants, sensors, disturbances, the simulated ODrive rig and the
# closed-loop runner. May use control/ and hal/ only (tools/check_layering.py).
file(GLOB CDPR_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(cdpr_sim STATIC ${CDPR_SIM_SOURCES})
target_link_libraries(cdpr_sim PUBLIC cdpr_control cdpr_hal nlohmann_json::nlohmann_json)
target_compile_definitions(cdpr_sim PRIVATE CDPR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
