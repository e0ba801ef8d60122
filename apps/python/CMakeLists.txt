# The Python module `shearrev` (pybind11): a second front end over lib/, like apps/shearrev. It
# adds no analysis of its own: the simulate config schema and run are lib/runs, the flow
# commands' block temperatures and --strict check are lib/results' (flow_inputs); the module
# compiles the CLI's reversal_pipeline.cpp instead of copying it.
pybind11_add_module(shearrev_python
  module.cpp
  py_common.cpp
  py_data.cpp
  py_reversal.cpp
  py_flow.cpp
  py_sim.cpp
  ${PROJECT_SOURCE_DIR}/apps/shearrev/reversal_pipeline.cpp)
set_target_properties(shearrev_python PROPERTIES
  OUTPUT_NAME shearrev
  # PYTHONPATH=<build>/python imports it from the build tree.
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
target_include_directories(shearrev_python PRIVATE ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(shearrev_python PRIVATE shearrev::core shearrev::io shearrev::calibration
                      shearrev::reversal shearrev::flow shearrev::fit shearrev::sim
                      shearrev::results shearrev::runs pybind11_json nlohmann_json::nlohmann_json CLI11::CLI11
                      tomlplusplus::tomlplusplus fmt::fmt shearrev_warnings)

# `cmake --install <build> --prefix P` puts the module into P/lib/pythonX.Y/site-packages (for
# P = ~/.local that is the user's site-packages, importable without PYTHONPATH).
set(SHEARREV_PYTHON_INSTALL_DIR
    "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages"
    CACHE STRING "Where `cmake --install` puts the Python module, relative to the prefix")
install(TARGETS shearrev_python LIBRARY DESTINATION ${SHEARREV_PYTHON_INSTALL_DIR}
        COMPONENT python)
