# libFuzzer targets (CDPR_FUZZ=ON, clang only; preset `fuzz`, run by
# tools/fuzz.sh). One executable per fuzz_<target>.cpp, seeds in
# corpus/<target>/. What each checks and the corpus policy: docs/testing.md.
set(CDPR_FUZZ_TARGETS odrive_can rig_config gains_file trajectory_csv flat_endpoints)
set(_cdpr_fuzz_libs_odrive_can cdpr_hal)
set(_cdpr_fuzz_libs_rig_config cdpr_loader)
set(_cdpr_fuzz_libs_gains_file cdpr_loader)
set(_cdpr_fuzz_libs_trajectory_csv cdpr_loader)
set(_cdpr_fuzz_libs_flat_endpoints cdpr_loader)

set(_cdpr_fuzz_executables)
foreach(target ${CDPR_FUZZ_TARGETS})
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE ${_cdpr_fuzz_libs_${target}})
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  list(APPEND _cdpr_fuzz_executables fuzz_${target})
endforeach()
add_custom_target(fuzzers DEPENDS ${_cdpr_fuzz_executables})
