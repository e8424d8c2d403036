# The `kerf` command line, in two binaries (tools/kerf/main.cc says why):
#   kerf         main.cc + the light commands (kerf_cli_light: the store,
#                --help, --version), linked --as-needed
#   kerf-engine  every command (kerf_cli), exec'd by kerf for the heavy ones
# Tests call the RunX functions of kerf_cli in-process.
set(kerf_light_commands cmd_maps.cc)
add_library(kerf_cli_light STATIC ${kerf_light_commands} version_text.cc engine_exec.cc)
target_include_directories(kerf_cli_light PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(kerf_cli_light
  PUBLIC kerf_mapstore kerf_tslam_io kerf_map_residuals CLI11::CLI11 nlohmann_json::nlohmann_json
  PRIVATE kerf_version kerf_warnings)
file(RELATIVE_PATH kerf_engine_relative ${CMAKE_INSTALL_FULL_BINDIR}
     ${CMAKE_INSTALL_FULL_LIBEXECDIR}/kerf/kerf-engine)
target_compile_definitions(kerf_cli_light PRIVATE KERF_VERSION="${PROJECT_VERSION}"
                                                 KERF_ENGINE_RELATIVE="${kerf_engine_relative}")

file(GLOB kerf_cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cc)
list(REMOVE_ITEM kerf_cli_sources ${kerf_light_commands})
list(TRANSFORM kerf_light_commands PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
list(REMOVE_ITEM kerf_cli_sources ${kerf_light_commands})
add_library(kerf_cli STATIC ${kerf_cli_sources})
target_include_directories(kerf_cli PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(kerf_cli
  PUBLIC kerf_cli_light kerf_core kerf_markers kerf_synth kerf_stripes kerf_slam kerf_tracking
         kerf_reconstruct kerf_mapstore kerf_tslam_io kerf_client kerf_record CLI11::CLI11
         nlohmann_json::nlohmann_json
  PRIVATE kerf_warnings)
target_compile_definitions(kerf_cli PRIVATE KERF_VERSION="${PROJECT_VERSION}")

add_executable(kerf main.cc)
target_link_libraries(kerf PRIVATE kerf_cli_light kerf_version kerf_warnings)
# Only the shared libraries the light commands use become NEEDED.
target_link_options(kerf PRIVATE -Wl,--as-needed)
install(TARGETS kerf RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(kerf_engine engine_main.cc)
set_target_properties(kerf_engine PROPERTIES OUTPUT_NAME kerf-engine)
target_link_libraries(kerf_engine PRIVATE kerf_cli kerf_warnings)
install(TARGETS kerf_engine RUNTIME DESTINATION ${CMAKE_INSTALL_LIBEXECDIR}/kerf)
