cmake_minimum_required(VERSION 3.25)
file(STRINGS lib/core/version.hpp _version_line REGEX "kVersion = ")
string(REGEX MATCH "[0-9]+\\.[0-9]+\\.[0-9]+" SHEARREV_VERSION "${_version_line}")
project(shearrev VERSION ${SHEARREV_VERSION} LANGUAGES C CXX)

# shearrev: shear-reversal analysis and critical-load-model simulation for dense suspensions.
# Every dependency comes from Debian 12 packages (see .ci/install-deps).

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(SHEARREV_WERROR "Treat compiler warnings as errors" OFF)
option(SHEARREV_BUILD_TESTS "Build the GoogleTest suites" ON)
option(SHEARREV_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(SHEARREV_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
option(SHEARREV_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)

# The Python module (apps/python, pybind11): ON by default when pybind11 and the Python headers
# are found. Debian's python3-numpy, -pytest, -pandas are for Debian's interpreter, so
# /usr/bin/python3 is preferred over another python3 earlier on PATH (pyenv, conda) unless
# Python3_EXECUTABLE is given. Sanitizer and fuzzer builds skip it: their runtime would have to
# be preloaded into the interpreter (tests/python is not run under ASan).
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter for apps/python")
endif()
set(_shearrev_python_default OFF)
if(NOT SHEARREV_SANITIZE AND NOT SHEARREV_BUILD_FUZZERS)
  find_package(Python3 3.9 COMPONENTS Interpreter Development.Module)
  if(Python3_FOUND)
    find_package(pybind11 2.10 CONFIG QUIET)
    find_package(pybind11_json CONFIG QUIET)
  endif()
  if(Python3_FOUND AND pybind11_FOUND AND pybind11_json_FOUND)
    set(_shearrev_python_default ON)
  endif()
endif()
option(SHEARREV_PYTHON "Build the Python module shearrev (apps/python)" ${_shearrev_python_default})
if(SHEARREV_PYTHON)
  if(NOT Python3_FOUND OR NOT pybind11_FOUND OR NOT pybind11_json_FOUND)
    message(FATAL_ERROR "SHEARREV_PYTHON needs python3-dev, pybind11-dev and pybind11-json-dev "
                        "(.ci/install-deps), or -DSHEARREV_PYTHON=OFF")
  endif()
endif()

find_program(SHEARREV_CCACHE ccache)
if(SHEARREV_CCACHE)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${SHEARREV_CCACHE})
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

add_library(shearrev_warnings INTERFACE)
target_compile_options(shearrev_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
  # g++ 12 warns on every field a designated initializer leaves at its in-class default,
  # which is exactly how our options structs are meant to be used.
  -Wno-missing-field-initializers)
if(SHEARREV_WERROR)
  target_compile_options(shearrev_warnings INTERFACE -Werror)
endif()

if(SHEARREV_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(SHEARREV_BUILD_FUZZERS)
  add_compile_options(-fsanitize=fuzzer-no-link,address -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(GSL REQUIRED)
find_package(Ceres 2.1 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
# PLplot (libplplot-dev + plplot-driver-cairo): figures of lib/report, SVG and PNG via cairo.
pkg_check_modules(PLPLOT REQUIRED IMPORTED_TARGET plplot)
# OpenMPI (libopenmpi-dev): only `shearrev sweep` uses it, to spread runs over ranks.
find_package(MPI REQUIRED COMPONENTS C)
# Debian 12's SuiteSparse 5.12 ships no CMake or pkg-config files for CHOLMOD.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
add_library(shearrev_cholmod INTERFACE)
target_include_directories(shearrev_cholmod SYSTEM INTERFACE ${CHOLMOD_INCLUDE_DIR})
target_link_libraries(shearrev_cholmod INTERFACE ${CHOLMOD_LIBRARY})

# shearrev_module(NAME DEPS...): one static library per folder under lib/, from every .cpp in it
# that is not a test or benchmark. Dependencies must follow ARCHITECTURE.md; the layering test in
# tests/core enforces the same map on #include lines.
function(shearrev_module name)
  file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lib/${name}/*.cpp)
  list(FILTER _src EXCLUDE REGEX "_(test|benchmark|fuzz)\\.cpp$")
  if(NOT _src)
    message(FATAL_ERROR "lib/${name} has no sources")
  endif()
  add_library(shearrev_${name} STATIC ${_src})
  if(SHEARREV_PYTHON)
    # The Python module is a shared object that links these static libraries.
    set_target_properties(shearrev_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  endif()
  target_include_directories(shearrev_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/lib)
  target_link_libraries(shearrev_${name} PUBLIC ${ARGN} PRIVATE shearrev_warnings)
  add_library(shearrev::${name} ALIAS shearrev_${name})
endfunction()

shearrev_module(core fmt::fmt)
shearrev_module(signal shearrev::core Eigen3::Eigen)
shearrev_module(io shearrev::core hdf5::hdf5)
target_include_directories(shearrev_io PRIVATE ${HDF5_INCLUDE_DIRS})
shearrev_module(calibration shearrev::core shearrev::signal tomlplusplus::tomlplusplus Eigen3::Eigen)
shearrev_module(reversal shearrev::core shearrev::signal shearrev::calibration Eigen3::Eigen)
shearrev_module(flow shearrev::core shearrev::signal shearrev::calibration Eigen3::Eigen)
# Ceres is seen only by lib/fit (its CHECKs abort, so inputs are validated before it runs).
shearrev_module(fit shearrev::core shearrev::signal shearrev::flow Ceres::ceres Eigen3::Eigen)
shearrev_module(sim shearrev::core shearrev::signal Eigen3::Eigen shearrev_cholmod Threads::Threads)
# OpenMP (GCC's libgomp, part of the compiler): the loops of the cg_jacobi solve when a run asks
# for threads > 1. Optional: without it (e.g. clang without libomp) those loops run serially.
find_package(OpenMP COMPONENTS CXX)
if(OpenMP_CXX_FOUND)
  target_link_libraries(shearrev_sim PRIVATE OpenMP::OpenMP_CXX)
  target_compile_definitions(shearrev_sim PRIVATE SHEARREV_HAVE_OPENMP=1)
endif()
# lib/results: the typed home of every result file (writers, readers, schemas, number format).
shearrev_module(results shearrev::core shearrev::calibration shearrev::reversal shearrev::flow shearrev::fit
                shearrev::sim nlohmann_json::nlohmann_json fmt::fmt)
# lib/report draws and assembles; it computes nothing (PLplot is seen only here).
shearrev_module(report shearrev::core shearrev::io shearrev::results PkgConfig::PLPLOT nlohmann_json::nlohmann_json fmt::fmt)

add_subdirectory(apps/shearrev)
if(SHEARREV_PYTHON)
  add_subdirectory(apps/python)
endif()

if(SHEARREV_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SHEARREV_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
