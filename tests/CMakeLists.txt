# One GoogleTest executable per module folder: tests/<module>/*_test.cpp -> shearrev_<module>_tests.
find_package(GTest REQUIRED)
include(GoogleTest)

set(SHEARREV_SHARED_DIR "${PROJECT_SOURCE_DIR}/../shared" CACHE PATH
    "The shared/ folder with real instrument files (shared/data/formats)")

# The real instrument files are not in the repository. On a clone without them the tests that
# read them skip (tests/test_paths.hpp; CI sets SHEARREV_REQUIRE_SHARED=1 to make them fail
# instead). Say so once: here at configure time, and as one skipped test in ctest's output whose
# name is the missing folder.
get_filename_component(_shared_formats "${SHEARREV_SHARED_DIR}/data/formats" ABSOLUTE)
if(NOT EXISTS "${_shared_formats}")
  message(WARNING "shearrev: ${_shared_formats} not found: the tests that read real instrument "
                  "files will skip (README, 'Tests'). Point -DSHEARREV_SHARED_DIR=... (or the "
                  "environment variable SHEARREV_SHARED_DIR) at a shared/ folder to run them.")
  set(_missing_test "real instrument files missing: ${_shared_formats}")
  add_test(NAME "${_missing_test}"
           COMMAND ${CMAKE_COMMAND} -E echo
                   "skipped: ${_shared_formats} not found; the tests that read it skip")
  set_tests_properties("${_missing_test}" PROPERTIES SKIP_REGULAR_EXPRESSION "skipped:"
                                                     LABELS shared)
endif()

function(shearrev_test_suite module)
  file(GLOB _tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*_test.cpp)
  if(NOT _tests)
    return()
  endif()
  add_executable(shearrev_${module}_tests ${_tests})
  target_include_directories(shearrev_${module}_tests PRIVATE ${PROJECT_SOURCE_DIR}
                             ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(shearrev_${module}_tests PRIVATE ${ARGN} GTest::gtest GTest::gtest_main
                        GTest::gmock shearrev_warnings)
  target_compile_definitions(shearrev_${module}_tests PRIVATE
    SHEARREV_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SHEARREV_SHARED_DIR="${SHEARREV_SHARED_DIR}"
    SHEARREV_FIXTURES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/fixtures"
    SHEARREV_BINARY="$<TARGET_FILE:shearrev>")
  if(module STREQUAL "apps")
    add_dependencies(shearrev_${module}_tests shearrev)
  endif()
  gtest_discover_tests(shearrev_${module}_tests DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS ${module})
endfunction()

shearrev_test_suite(core shearrev::core)
shearrev_test_suite(signal shearrev::signal)
shearrev_test_suite(io shearrev::io nlohmann_json::nlohmann_json)
shearrev_test_suite(calibration shearrev::calibration shearrev::io)
shearrev_test_suite(reversal shearrev::reversal shearrev::io)
shearrev_test_suite(flow shearrev::flow)
shearrev_test_suite(fit shearrev::fit)
shearrev_test_suite(sim shearrev::sim)
shearrev_test_suite(report shearrev::report)
shearrev_test_suite(results shearrev::results shearrev::flow)
shearrev_test_suite(runs shearrev::runs)
shearrev_test_suite(apps shearrev::io nlohmann_json::nlohmann_json)

if(SHEARREV_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

# The Python module's tests (tests/python, pytest; one ctest test per file), run with the
# interpreter the module was built for. Not under the sanitizers (SHEARREV_PYTHON is off there:
# the ASan runtime would have to be preloaded into python3).
if(SHEARREV_PYTHON)
  set(_python_env
      "PYTHONPATH=${CMAKE_BINARY_DIR}/python"
      "SHEARREV_BINARY=$<TARGET_FILE:shearrev>"
      "SHEARREV_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
      "SHEARREV_SHARED_DIR=${SHEARREV_SHARED_DIR}")
  file(GLOB _python_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/test_*.py)
  foreach(_file ${_python_tests})
    get_filename_component(_name ${_file} NAME_WE)
    add_test(NAME python.${_name}
             COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${_file}
             WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(python.${_name} PROPERTIES LABELS python ENVIRONMENT "${_python_env}")
  endforeach()
  # The example notebook, executed by jupyter nbconvert; skipped (exit 77) when nbconvert or
  # ipykernel is missing, unless SHEARREV_REQUIRE_NOTEBOOK=1 (CI).
  add_test(NAME python.example_notebook
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/python/run_notebook.py
                   ${PROJECT_SOURCE_DIR}/data/example/reversal.ipynb
                   ${CMAKE_CURRENT_BINARY_DIR}/notebook)
  set_tests_properties(python.example_notebook PROPERTIES LABELS python SKIP_RETURN_CODE 77
                       ENVIRONMENT "${_python_env}")
endif()
