# Simulated plants, disturbances and the closed-loop runner (winchsim).
file(GLOB CDPR_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER CDPR_SIM_SOURCES EXCLUDE REGEX ".*/winchsim_main\\.cpp$")
add_library(cdpr_sim STATIC ${CDPR_SIM_SOURCES})
target_link_libraries(cdpr_sim PUBLIC cdpr_control cdpr_loader cdpr_hal nlohmann_json::nlohmann_json)
target_compile_definitions(cdpr_sim PRIVATE CDPR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(winchsim winchsim_main.cpp)
target_link_libraries(winchsim PRIVATE cdpr_sim CLI11::CLI11)
target_compile_definitions(winchsim PRIVATE CDPR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
