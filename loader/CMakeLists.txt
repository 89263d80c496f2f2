# Start-up loading of rig configs, gains and trajectories (YAML / CSV) into
# the types their consumers define (control/, hal/, firmware/, sim/). Every
# error names the file and key/line. Used by app/ (and tests, fuzzers) only.
file(GLOB CDPR_LOADER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(cdpr_loader STATIC ${CDPR_LOADER_SOURCES})
target_link_libraries(cdpr_loader PUBLIC cdpr_control PRIVATE yaml-cpp)
