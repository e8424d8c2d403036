# The `kerf` command line: main.cc dispatches to cmd_<name>.cc.
file(GLOB kerf_cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cc)
add_library(kerf_cli STATIC ${kerf_cli_sources})
target_include_directories(kerf_cli PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(kerf_cli
  PUBLIC kerf_core kerf_markers kerf_synth kerf_stripes kerf_slam kerf_tracking kerf_reconstruct kerf_mapstore kerf_tslam_io kerf_client
         CLI11::CLI11 nlohmann_json::nlohmann_json
  PRIVATE kerf_warnings)
target_compile_definitions(kerf_cli PRIVATE KERF_VERSION="${PROJECT_VERSION}")

add_executable(kerf main.cc)
target_link_libraries(kerf PRIVATE kerf_cli kerf_warnings)
target_compile_definitions(kerf PRIVATE KERF_VERSION="${PROJECT_VERSION}")
install(TARGETS kerf RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
