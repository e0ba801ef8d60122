file(GLOB _cmd_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(shearrev ${_cmd_sources})
target_include_directories(shearrev PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(shearrev PRIVATE shearrev::core shearrev::io shearrev::calibration
                      shearrev::reversal shearrev::flow shearrev::fit shearrev::sim shearrev::report shearrev::results shearrev::runs MPI::MPI_C CLI11::CLI11 nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus
                      fmt::fmt shearrev_warnings)
