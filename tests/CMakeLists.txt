include(GoogleTest)

# One gtest executable per test file: <module>_<file>, e.g. control_test_kinematics.
# Every test carries its layer label (one label: gtest_discover_tests keeps
# only the first element of a LABELS list):
#   unit  : fast, pure functions            (tests/control, tests/loader, tests/hal)
#   sim   : closed-loop simulation tests    (tests/sim, tests/firmware)
#   hil   : the real kernel CAN stack on vcan (through tools/vcan-vm where the
#           kernel has no CAN), one ctest entry per executable so the VM boots once
#   tools : scripts (plots, formatting)
#   slow  : long simulation suites, run separately (ctest -L slow); not in the default run
function(cdpr_add_test_dir dir labels)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/test_*.cpp)
  list(FILTER srcs EXCLUDE REGEX "_vcan\\.cpp$")
  foreach(src ${srcs})
    get_filename_component(stem ${src} NAME_WE)
    set(name ${dir}_${stem})
    add_executable(${name} ${src})
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main Threads::Threads)
    target_compile_definitions(${name} PRIVATE CDPR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    gtest_discover_tests(${name}
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
      PROPERTIES LABELS "${labels}"
      DISCOVERY_TIMEOUT 60)
  endforeach()
endfunction()

cdpr_add_test_dir(control "unit" cdpr_control)
cdpr_add_test_dir(loader "unit" cdpr_loader)
cdpr_add_test_dir(hal "unit" cdpr_hal)
cdpr_add_test_dir(sim "sim" cdpr_sim)
cdpr_add_test_dir(firmware "sim" cdpr_firmware_sim)

# SocketCanBus against the real kernel CAN stack on vcan0/vcan1. Where this
# kernel has no CAN (AF_CAN: EAFNOSUPPORT) tools/vcan-vm runs the binary in a
# throwaway qemu VM whose kernel has vcan; it is never skipped.
add_executable(hal_test_socketcan_vcan hal/test_socketcan_vcan.cpp)
target_include_directories(hal_test_socketcan_vcan PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hal_test_socketcan_vcan PRIVATE cdpr_hal GTest::gtest GTest::gtest_main Threads::Threads)
add_test(NAME hil.socketcan_vcan
  COMMAND ${PROJECT_SOURCE_DIR}/tools/vcan-vm --timeout 300 -- $<TARGET_FILE:hal_test_socketcan_vcan>)
set_tests_properties(hil.socketcan_vcan PROPERTIES LABELS "hil" TIMEOUT 900 RUN_SERIAL TRUE WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})

# The plotting tool's own test (Debian's python3-matplotlib).
find_program(CDPR_DEBIAN_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(CDPR_DEBIAN_PYTHON)
  add_test(NAME tools.plot_run COMMAND ${CDPR_DEBIAN_PYTHON} ${PROJECT_SOURCE_DIR}/tools/test_plot_run.py)
  set_tests_properties(tools.plot_run PROPERTIES LABELS "tools" TIMEOUT 300)
endif()

# winchctl end to end without CAN: --sim with metrics, log and plots, a CSV
# trajectory, and bad input refused before any bus is opened.
if(CDPR_DEBIAN_PYTHON AND TARGET winchctl)
  add_test(NAME sim.winchctl_cli
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/firmware/winchctl_cli.sh $<TARGET_FILE:winchctl> ${CMAKE_BINARY_DIR}/winchctl_cli)
  set_tests_properties(sim.winchctl_cli PROPERTIES LABELS "sim" TIMEOUT 300)
endif()

find_program(CDPR_CLANG_FORMAT clang-format)
if(CDPR_CLANG_FORMAT)
  add_test(NAME tools.clang_format COMMAND ${PROJECT_SOURCE_DIR}/tools/check_format.sh)
  set_tests_properties(tools.clang_format PROPERTIES LABELS "tools")
endif()

# HIL: the simulated rig (winchsim serve) and the firmware (winchctl) as two
# processes on vcan0/vcan1 (in the qemu VM where the kernel has no CAN).
add_test(NAME hil.two_process_vcan
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/hil/two_process_vcan.sh ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/hil)
set_tests_properties(hil.two_process_vcan PROPERTIES LABELS "hil" TIMEOUT 900 RUN_SERIAL TRUE)

# The loop-timing benchmark (bench/loop_timing.sh: winchctl --sim --realtime
# next to cyclictest) must keep running: one 1 s round, the table printed,
# no timing checked. Needs Debian's rt-tests (tools/deps.sh installs it);
# skipped (77) where SCHED_FIFO is not permitted.
find_program(CDPR_CYCLICTEST cyclictest)
if(CDPR_CYCLICTEST AND TARGET winchctl)
  add_test(NAME tools.loop_timing_smoke
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/loop_timing_smoke.sh $<TARGET_FILE:winchctl> ${CMAKE_BINARY_DIR}/loop_timing_smoke)
  set_tests_properties(tools.loop_timing_smoke PROPERTIES LABELS "tools" TIMEOUT 60 SKIP_RETURN_CODE 77
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endif()
