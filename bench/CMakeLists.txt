# Google Benchmark programs: bench/<name>_benchmark.cpp -> bench_<name>. Speed is measured here,
# never with timed assertions in tests.
file(GLOB _benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_benchmark.cpp)
foreach(_src ${_benches})
  get_filename_component(_name ${_src} NAME_WE)
  string(REGEX REPLACE "_benchmark$" "" _name ${_name})
  add_executable(bench_${_name} ${_src})
  target_include_directories(bench_${_name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(bench_${_name} PRIVATE SHEARREV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(bench_${_name} PRIVATE shearrev::io shearrev::calibration
                        shearrev::reversal shearrev::flow shearrev::fit shearrev::sim shearrev::report benchmark::benchmark shearrev_warnings)
endforeach()
