# libFuzzer targets: tests/fuzz/<name>_fuzz.cpp -> fuzz_<name>. Built only with the `fuzz` preset
# (clang). CI runs each for a bounded time, seeded with the real files (see .ci/run-fuzzers).
file(GLOB _fuzzers CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_fuzz.cpp)
foreach(_src ${_fuzzers})
  get_filename_component(_name ${_src} NAME_WE)
  string(REGEX REPLACE "_fuzz$" "" _name ${_name})
  add_executable(fuzz_${_name} ${_src})
  target_link_libraries(fuzz_${_name} PRIVATE shearrev::io shearrev::calibration shearrev::results)
  target_link_options(fuzz_${_name} PRIVATE -fsanitize=fuzzer)
endforeach()
